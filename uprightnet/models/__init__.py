"""Networks: UprightNet (per-pixel surface frames, layout vectors and weights) and the paper's
learned baselines on the same encoders; :func:`build_model` makes the one a config names."""

from __future__ import annotations

from torch import nn

from uprightnet.models.uprightnet import ModelConfig, Prediction, UprightNet

__all__ = ["ModelConfig", "Prediction", "UprightNet", "build_model"]


def build_model(config: ModelConfig) -> nn.Module:
    """:class:`UprightNet` for ``head="uprightnet"``, else a
    :class:`~uprightnet.models.baselines.BaselineNet`."""
    if config.head == "uprightnet":
        return UprightNet(config)
    from uprightnet.models.baselines import BaselineNet

    return BaselineNet(config)
