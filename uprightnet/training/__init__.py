"""Training: the configs (:mod:`~uprightnet.training.config`), the losses
(:mod:`~uprightnet.training.losses`), the quarter-turned squares of the orientation loss
(:mod:`~uprightnet.training.turns`), the run folder (:mod:`~uprightnet.training.run_folder`) and the
loop with its exact resume and DDP (:mod:`~uprightnet.training.loop`); checkpoints are read and
written by :mod:`uprightnet.checkpoints`, below training."""

from uprightnet.training.losses import frame_loss, gradient_loss, orientation_loss

__all__ = ["frame_loss", "gradient_loss", "orientation_loss"]
