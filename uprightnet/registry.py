"""Named models: ``load_model(name_or_path)`` maps a registry name or a checkpoint path to a model.

Weights load with ``weights_only=True`` and ``strict=True`` (a mismatch is an error, never a
silent partial load). The shipped models are stored in int8 or float16 inside the package and used
in float32 (:func:`uprightnet.checkpoints.dequantize`). The registry sits on the models and the
checkpoint reader, below training and inference, which both load networks from it.
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import TYPE_CHECKING

if TYPE_CHECKING:  # torch only where a network is loaded: resolving a name needs none
    import torch
    from torch import nn

WEIGHTS_DIR = Path(__file__).resolve().parent / "weights"
MODELS = {
    "real-lite0-turns": "uprightnet-real-lite0-turns.pt",
    "real-lite0-reg": "uprightnet-real-lite0-reg.pt",
    "synthetic-r18": "uprightnet-synthetic-r18.pt",
    "orientation-lite1": "uprightnet-orientation-lite1.pt",
}
"""Registry names -> files in ``uprightnet/weights``; see ``docs/model-card.md`` (and its appendix,
``docs/model-lineage.md``)."""
ALIASES = {"real-lite0": "real-lite0-turns"}
"""Old names that keep working: ``real-lite0`` is now its own run continued (the package holds one
EfficientNet-Lite0 model, to stay within its 25 MB)."""
DEFAULT_MODEL = "real-lite0-reg"
"""The default up-vector network: a pitch and roll regression on EfficientNet-Lite0 (int8
weights), the estimator's prior and the ``network`` method's answer (more accurate on held-out
photos than the UprightNet below, and faster)."""
DEFAULT_MAPS_MODEL = "real-lite0-turns"
"""The UprightNet whose per-pixel maps (surface frames, layout, weights) the estimator returns on
request, since the default up-vector network has none."""
DEFAULT_ORIENTATION_MODEL = "orientation-lite1"
"""The quarter-turn classifier the estimator asks whether a photo is sideways (int8 weights)."""


def resolve(name_or_path: str | None = None) -> Path:
    """The checkpoint file of a registry name (default: :data:`DEFAULT_MODEL`) or a path."""
    name = ALIASES.get(name_or_path or DEFAULT_MODEL, name_or_path or DEFAULT_MODEL)
    if name in MODELS:
        path = WEIGHTS_DIR / MODELS[name]
        if not path.exists():
            raise FileNotFoundError(f"the packaged model {name!r} is missing ({path})")
        return path
    path = Path(name)
    if not path.exists():
        raise FileNotFoundError(
            f"{name!r} is neither a model name ({', '.join([*MODELS, *ALIASES])}) nor a checkpoint file"
        )
    return path


def load_model(name_or_path: str | None = None, device: str | torch.device = "cpu") -> nn.Module:
    """The checkpoint's network (an :class:`~uprightnet.models.UprightNet`, or a baseline of
    :mod:`uprightnet.models.baselines`) in eval mode on ``device`` (float32 weights)."""
    from uprightnet.checkpoints import dequantize, load_checkpoint
    from uprightnet.config import ConfigError, check_device, from_dict
    from uprightnet.models import ModelConfig, build_model

    check_device(str(device))
    path = resolve(name_or_path)
    state = load_checkpoint(path, map_location="cpu")
    try:
        config = from_dict(ModelConfig, state.get("model_config"))
        # the checkpoint holds every weight: never fetch ImageNet weights only to overwrite them
        model = build_model(dataclasses.replace(config, pretrained=False))
        weights = dequantize(state["model"])
        model.load_state_dict(weights, strict=True)
    except (ConfigError, RuntimeError, AttributeError, TypeError) as error:
        first = str(error).strip().splitlines()[0] if str(error).strip() else type(error).__name__
        raise ValueError(f"{path}: its model config does not match its weights ({first})") from None
    return model.to(device).eval()
