"""The estimator's networks, each loaded on first use and kept: the up-vector network, a second one
averaged in where the estimate rests on the network, the UprightNet whose per-pixel maps are
returned on request and the quarter-turn classifier (:class:`Networks`).

Where they run in float32 on the CPU (:attr:`EstimatorConfig.runtime` ``auto`` or ``onnx``) and a
network has a whole graph (:mod:`uprightnet.inference.graphs`: the default up-vector network and
the classifier), :meth:`Networks.graph` gives it, and torch is never imported. Otherwise each
comes from the registry (:func:`uprightnet.registry.load_model`) as a torch module, channels-last,
its encoder on ONNX Runtime where :attr:`EstimatorConfig.runtime` says so
(:mod:`uprightnet.inference.runtime`); the classifier with its batch norms folded into its
convolutions."""

from __future__ import annotations

import logging
from pathlib import Path
from typing import TYPE_CHECKING

from uprightnet.inference.config import EstimatorConfig
from uprightnet.inference.graphs import Graph, Role, load_graph
from uprightnet.precision import autocast_dtype, float32_on_cpu

if TYPE_CHECKING:
    import torch
else:  # imported where a torch network is first needed
    from uprightnet.lazy import torch_lazy as torch

__all__ = ["ROLES", "Networks"]

ROLES = ("model", "second_model", "maps_model", "orientation_model")
"""The networks of an estimator, by the :class:`EstimatorConfig` field that names each."""

log = logging.getLogger(__name__)


def _export_with_torch(checkpoint: Path, role: Role, size: tuple[int, int]) -> bytes | None:
    """A graph made by torch (:func:`uprightnet.inference.runtime.export_graph`)."""
    from uprightnet.inference.runtime import export_graph

    return export_graph(checkpoint, role, size)


class Networks:
    """The networks of one :class:`~uprightnet.inference.Estimator` (``config``), each loaded
    the first time it is asked for."""

    def __init__(self, config: EstimatorConfig) -> None:
        self.config = config
        self._model: torch.nn.Module | None = None
        self._orientation_model: torch.nn.Module | None = None
        self._second_model: torch.nn.Module | None = None
        self._maps_model: torch.nn.Module | None = None
        self._graphs: dict[tuple[str, tuple[int, int]], Graph | None] = {}

    def loaded(self) -> set[str]:
        """The names of the networks loaded so far (``model``, ``second_model``, ``maps_model``,
        ``orientation_model``), as torch modules or graphs."""
        held = {
            "model": self._model,
            "second_model": self._second_model,
            "maps_model": self._maps_model,
            "orientation_model": self._orientation_model,
        }
        graphs = {role for (role, _), graph in self._graphs.items() if graph is not None}
        return {name for name, net in held.items() if net is not None} | graphs

    def runtimes(self) -> dict[str, str]:
        """How each network loaded so far runs: ``graph`` (whole, on ONNX Runtime), ``onnx`` (its
        encoder on ONNX Runtime, the rest in torch) or ``torch``."""
        out = {role: "graph" for (role, _), graph in self._graphs.items() if graph is not None}
        for role in ROLES:
            net = getattr(self, f"_{role}")
            if net is not None and role not in out:
                from uprightnet.inference.runtime import OnnxEncoder  # torch is loaded: a torch network is

                out[role] = "onnx" if isinstance(getattr(net, "encoder", None), OnnxEncoder) else "torch"
        return out

    def graphs_allowed(self) -> bool:
        """Whether the networks may run as whole graphs: ``runtime`` not ``torch``, the CPU, float32."""
        config = self.config
        return config.runtime != "torch" and config.device == "cpu" and float32_on_cpu(config.precision)

    def graph(self, role: str, size: tuple[int, int]) -> Graph | None:
        """The whole graph of the network named by ``role`` (``model``, ``second_model`` or
        ``orientation_model``) for inputs of ``size = (W, H)``, loaded (or exported) on first use;
        ``None`` where that network runs in torch (see the module) or there is none."""
        key = (role, size)
        if key not in self._graphs:
            from uprightnet.registry import resolve

            name = getattr(self.config, role)
            graph = None
            if self.graphs_allowed() and role != "maps_model" and (name is not None or role == "model"):
                kind: Role = "turns" if role == "orientation_model" else "up"
                graph = load_graph(resolve(name), kind, size, self.config.threads, _export_with_torch)
            self._graphs[key] = graph
        return self._graphs[key]

    def _load(self, name: str | None) -> torch.nn.Module:
        from uprightnet.registry import load_model

        model = load_model(name, self.config.device)
        return model.to(memory_format=torch.channels_last)  # 1.5-3x faster convolutions on CPUs

    def _on_runtime(self, model: torch.nn.Module, role: str) -> torch.nn.Module:
        """``model`` with its encoder on ONNX Runtime where :attr:`EstimatorConfig.runtime` says so
        (:mod:`uprightnet.inference.runtime`); as it is otherwise."""
        from uprightnet.inference.graphs import onnx_available
        from uprightnet.inference.runtime import onnx_encoder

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
                "on a CPU without AMX) and a network that takes the image alone"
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
            from uprightnet.models.fusion import fuse_for_inference

            self._orientation_model = self._on_runtime(fuse_for_inference(model), "orientation model")
        return self._orientation_model

    def load(self, return_maps: bool = False) -> None:
        """Load now every network an estimate asks (each loads on first use otherwise): before
        worker processes are forked to share them. Graphs load for a landscape photo's sizes
        (another size loads on first use)."""
        from uprightnet.inference.images import network_input_size

        config = self.config
        size = network_input_size(3, 4, config.network_area, aspect=config.network_aspect)
        if config.method != "lines" or return_maps:
            if self.graph("model", size) is None:
                _ = self.model
        if return_maps:
            _ = self.maps_model
        if config.method != "lines":
            if config.second_model is not None and self.graph("second_model", size) is None:
                _ = self.second_model
            if config.detect_turns and config.orientation_model is not None:
                sides = {config.orientation_side, config.turn_glance_side or config.orientation_side}
                if any(self.graph("orientation_model", (s, s)) is None for s in sides):
                    _ = self.orientation_model
