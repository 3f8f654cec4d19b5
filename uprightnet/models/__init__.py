"""Networks: UprightNet (per-pixel surface frames, layout vectors and weights) and the paper's
learned baselines on the same encoders, and a quarter-turn classifier of its own;
:func:`build_model` makes the one a config names."""

from __future__ import annotations

from torch import nn

from uprightnet.models.uprightnet import ModelConfig, Prediction, UprightNet

__all__ = ["ModelConfig", "Prediction", "UprightNet", "build_model"]


def build_model(config: ModelConfig) -> nn.Module:
    """:class:`UprightNet` for ``head="uprightnet"``, an
    :class:`~uprightnet.models.orientation.OrientationNet` for ``head="orientation"``, else a
    :class:`~uprightnet.models.baselines.BaselineNet`."""
    if config.head == "uprightnet":
        return UprightNet(config)
    if config.classifier:
        from uprightnet.models.orientation import OrientationNet

        return OrientationNet(config)
    from uprightnet.models.baselines import BaselineNet

    return BaselineNet(config)
