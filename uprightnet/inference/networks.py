"""The estimator's networks, each loaded on first use and kept: the up-vector network, a second one
averaged in where the estimate rests on the network, the UprightNet whose per-pixel maps are
returned on request and the quarter-turn classifier (:class:`Networks`). Each comes from the
registry (:func:`uprightnet.registry.load_model`), channels-last, its encoder on ONNX Runtime
where :attr:`EstimatorConfig.runtime` says so (:mod:`uprightnet.inference.runtime`); the
classifier with its batch norms folded into its convolutions."""

from __future__ import annotations

import logging

import torch

from uprightnet.inference.config import EstimatorConfig
from uprightnet.models.fusion import fuse_for_inference
from uprightnet.precision import autocast_dtype

__all__ = ["Networks"]

log = logging.getLogger(__name__)


class Networks:
    """The networks of one :class:`~uprightnet.inference.Estimator` (``config``), each loaded
    the first time it is asked for."""

    def __init__(self, config: EstimatorConfig) -> None:
        self.config = config
        self._model: torch.nn.Module | None = None
        self._orientation_model: torch.nn.Module | None = None
        self._second_model: torch.nn.Module | None = None
        self._maps_model: torch.nn.Module | None = None

    def loaded(self) -> set[str]:
        """The names of the networks loaded so far (``model``, ``second_model``, ``maps_model``,
        ``orientation_model``)."""
        held = {
            "model": self._model,
            "second_model": self._second_model,
            "maps_model": self._maps_model,
            "orientation_model": self._orientation_model,
        }
        return {name for name, net in held.items() if net is not None}

    def _load(self, name: str | None) -> torch.nn.Module:
        from uprightnet.registry import load_model

        model = load_model(name, self.config.device)
        return model.to(memory_format=torch.channels_last)  # 1.5-3x faster convolutions on CPUs

    def _on_runtime(self, model: torch.nn.Module, role: str) -> torch.nn.Module:
        """``model`` with its encoder on ONNX Runtime where :attr:`EstimatorConfig.runtime` says so
        (:mod:`uprightnet.inference.runtime`); as it is otherwise."""
        from uprightnet.inference.runtime import onnx_available, onnx_encoder

        config = self.config
        device = torch.device(config.device)
        encoder = getattr(model, "encoder", None)
        fits = (
            device.type == "cpu"
            and autocast_dtype(config.precision, device) is None
            and isinstance(encoder, torch.nn.Module)
            and getattr(encoder, "ray_conv", None) is None
        )
        if config.runtime == "onnx" and not (fits and onnx_available()):
            raise ValueError(
                "runtime onnx needs onnxruntime installed, the CPU, float32 (precision fp32, or auto "
                "on a CPU without native bfloat16) and a network that takes the image alone"
            )
        if config.runtime == "torch" or not fits or not onnx_available():
            return model
        assert isinstance(encoder, torch.nn.Module)
        try:
            model.encoder = onnx_encoder(encoder, config.threads)
        except Exception as error:  # an encoder the exporter cannot take: torch runs it, slower
            if config.runtime == "onnx":
                raise
            log.warning("ONNX Runtime could not take the %s encoder (%s); torch runs it", role, error)
        return model

    def _load_up_network(self, name: str | None, role: str) -> torch.nn.Module:
        """An up-vector network (not a quarter-turn classifier) for ``role``."""
        model = self._load(name)
        if getattr(getattr(model, "config", None), "classifier", False):
            raise ValueError(
                f"{role} {name!r} is a quarter-turn classifier, not an up-vector network: "
                "give it as orientation_model"
            )
        return self._on_runtime(model, role)

    @property
    def model(self) -> torch.nn.Module:
        if self._model is None:
            self._model = self._load_up_network(self.config.model, "model")
        return self._model

    @property
    def second_model(self) -> torch.nn.Module | None:
        """The second up-vector network (loaded on first use), or ``None``."""
        if self._second_model is None and self.config.second_model is not None:
            self._second_model = self._load_up_network(self.config.second_model, "second_model")
        return self._second_model

    @property
    def maps_model(self) -> torch.nn.Module | None:
        """The UprightNet of :attr:`EstimatorConfig.maps_model` (loaded on first use), or ``None``."""
        if self._maps_model is None and self.config.maps_model is not None:
            model = self._load_up_network(self.config.maps_model, "maps_model")
            if not hasattr(model, "maps"):
                raise ValueError(f"maps_model {self.config.maps_model!r} has no per-pixel maps")
            self._maps_model = model
        return self._maps_model

    @property
    def orientation_model(self) -> torch.nn.Module | None:
        """The quarter-turn classifier (loaded on first use), or ``None`` to use the network's head."""
        if self.config.orientation_model is None:
            return None
        if self._orientation_model is None:
            model = self._load(self.config.orientation_model)
            if not hasattr(model, "turn_logits"):
                raise ValueError(
                    f"orientation_model {self.config.orientation_model!r} does not tell quarter-turns"
                )
            # its norms folded into its convolutions: a seventh of its time. Not the up-vector
            # networks': under bfloat16 the folded weights round differently, which moves their
            # answers by 0.1 deg in the median (up to 2 deg), and their figures were set unfolded
            self._orientation_model = self._on_runtime(fuse_for_inference(model), "orientation model")
        return self._orientation_model

    def load(self, return_maps: bool = False) -> None:
        """Load now every network an estimate asks (each loads on first use otherwise): before
        worker processes are forked to share them."""
        config = self.config
        if config.method != "lines" or return_maps:
            _ = self.model
        if return_maps:
            _ = self.maps_model
        if config.method != "lines":
            _ = self.second_model
            if config.detect_turns:
                _ = self.orientation_model
