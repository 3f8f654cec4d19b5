"""Training: losses (and, later, the loop, checkpoints and configs)."""

from uprightnet.training.losses import frame_loss, gradient_loss, orientation_loss

__all__ = ["frame_loss", "gradient_loss", "orientation_loss"]
