"""Networks: they predict per-pixel surface frames, layout vectors and weights, nothing else."""

from uprightnet.models.uprightnet import ModelConfig, Prediction, UprightNet

__all__ = ["ModelConfig", "Prediction", "UprightNet"]
