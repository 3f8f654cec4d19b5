"""The estimator: :class:`Estimator` (the networks loaded once, for many photos) and the one-call
:func:`estimate`. Every caller (the Python API, the CLI, ``evaluate``) runs
:meth:`Estimator.estimate`; see :mod:`uprightnet.inference` for the methods and the order in which
intrinsics are taken."""

from __future__ import annotations

import contextlib
import functools
import itertools
import logging
import math
import time
from collections.abc import Callable, Generator, Iterable, Iterator, Sequence
from concurrent.futures import Future, ThreadPoolExecutor
from dataclasses import dataclass, replace
from typing import TYPE_CHECKING, Any, TypeVar

import numpy as np

from uprightnet.data.images import ImageError, LoadedImage
from uprightnet.geometry.angles import pitch_roll_from_up, up_from_pitch_roll
from uprightnet.geometry.camera import centring_rotation, mirror, quarter_turn
from uprightnet.geometry.looks import softmax, turned_looks, turns_from_logits
from uprightnet.geometry.uncertainty import pitch_focal_sensitivity
from uprightnet.inference.config import EstimatorConfig
from uprightnet.inference.graphs import ProcessThread
from uprightnet.inference.images import (
    ImageLike,
    as_rgb8,
    given_intrinsics,
    input_intrinsics,
    network_input_size,
    prepare_image,
)
from uprightnet.inference.networks import Networks
from uprightnet.inference.result import Estimate
from uprightnet.inference.turns import (
    axis_line_strength,
    glance_decision,
    line_supported_turn,
    square_views,
    turn_decision,
)
from uprightnet.lazy import is_tensor, torch_loaded
from uprightnet.lines.detect import detect_segments, working_scale
from uprightnet.lines.fit import LineConfig, fit_up
from uprightnet.lines.focal import focal_from_fov, intrinsics, search_focal
from uprightnet.methods import Method
from uprightnet.precision import autocast_dtype

if TYPE_CHECKING:
    import torch
else:  # imported where a network runs in torch (not where every network is a graph)
    from uprightnet.lazy import torch_lazy as torch

__all__ = ["Estimator", "estimate"]

log = logging.getLogger(__name__)
T = TypeVar("T")


def _on_threads(method: Callable[..., T]) -> Callable[..., T]:
    """An :class:`Estimator` method run with torch on the estimator's threads (``_threads``)."""

    @functools.wraps(method)
    def wrapper(self: Estimator, *args: Any, **kwargs: Any) -> T:
        with self._threads():
            return method(self, *args, **kwargs)

    return wrapper


@dataclass
class _Prepared:
    """An image decoded and its segments found: the part of an estimate that needs no network."""

    rgb: np.ndarray
    loaded: LoadedImage | None
    segments: np.ndarray | None
    times: dict[str, float]
    lines: LineConfig  # the line fit's settings for these segments (their noise at LSD's scale)
    pending: Future[tuple[np.ndarray | None, LineConfig, float]] | None = None
    focal_sigma_log: float | None = None  # the estimated focal length's, once it is estimated
    """The segments still being found in a thread (:meth:`Estimator.estimate`): ``ready`` waits."""

    def ready(self) -> _Prepared:
        """This, its segments found (waiting for the thread that finds them, if any)."""
        if self.pending is not None:
            self.segments, self.lines, seconds = self.pending.result()
            self.times["lines"] = seconds
            self.pending = None
        return self


@dataclass
class _NetworkAnswer:
    """What the up-vector network says about a photo (:meth:`Estimator._network`)."""

    up: np.ndarray  # (3,) unit up vector, the mean of its looks
    maps: dict[str, np.ndarray] | None = None  # on request (see _network)
    turns: np.ndarray | None = None  # (4,) its orientation head's quarter-turn probabilities
    sigma: np.ndarray | None = None  # (2,) pitch and roll standard deviations (radians), where it gives them

    def averaged(self, other: _NetworkAnswer) -> _NetworkAnswer:
        """This answer's up vector averaged with ``other``'s (the mirror image's, a second network's),
        and their standard deviations (the mean of those given: two looks at one photo are not
        independent, so averaging them claims no more certainty)."""
        sigmas = [a.sigma for a in (self, other) if a.sigma is not None]
        sigma = np.mean(sigmas, axis=0) if sigmas else None
        return replace(self, up=_mean_direction(np.stack([self.up, other.up])), sigma=sigma)


_NETWORK_FIELDS = frozenset(
    ("model", "second_model", "maps_model", "orientation_model", "device", "precision", "runtime", "method")
)
"""The :class:`EstimatorConfig` fields that choose or run the networks (:meth:`Estimator.sharing`)."""


class Estimator:
    """Reusable estimation (the network is loaded once, on first use).

    Example:
        >>> est = Estimator(method="hybrid").estimate("photo.jpg")  # doctest: +SKIP
        >>> est.pitch_deg, est.roll_deg  # doctest: +SKIP
    """

    def __init__(self, config: EstimatorConfig | None = None, **overrides: Any) -> None:
        base = config or EstimatorConfig()
        self.config = replace(base, **overrides) if overrides else base
        self.networks = Networks(self.config)
        self._lines_thread = ProcessThread("uprightnet-lines")  # the segments, beside the networks
        self.lines_beside_networks = True
        """:meth:`estimate` finds a photo's segments in a thread beside the networks (on two cores
        LSD's time is hidden); a worker process of :mod:`~uprightnet.inference.parallel`, whose
        cores the other workers keep busy, finds them in turn instead (3-5% more photos a
        second: no two threads of one process taking turns on a core)."""

    def sharing(self, **overrides: Any) -> Estimator:
        """An estimator of this one's config with ``overrides`` that shares its networks (loaded
        once): only settings that do not choose or run the networks may change (a clip's frames
        estimated with ``detect_turns=False`` once its orientation is known, say)."""
        chosen = sorted(set(overrides) & _NETWORK_FIELDS)
        if chosen:
            raise ValueError(f"these settings choose the networks, make a new Estimator: {', '.join(chosen)}")
        other = Estimator(replace(self.config, **overrides))
        other.networks = self.networks
        return other

    @staticmethod
    def _input(small: np.ndarray) -> np.ndarray:
        """``(h, w, 3)`` uint8 -> ``(1, 3, h, w)`` float32 in [0, 1]."""
        return np.ascontiguousarray(small.transpose(2, 0, 1)[None], dtype=np.float32) / np.float32(255)

    def _tensor(self, x: np.ndarray) -> torch.Tensor:
        """A network input ``(B, 3, h, w)`` (:meth:`_input`) as a channels-last tensor on the device."""
        t = torch.from_numpy(np.ascontiguousarray(x)).to(self.config.device)
        return t.contiguous(memory_format=torch.channels_last)

    @contextlib.contextmanager
    def _inference(self) -> Iterator[None]:
        """No gradients; autocast as :attr:`EstimatorConfig.precision` says; torch's threads as
        :attr:`EstimatorConfig.threads` says."""
        device = torch.device(self.config.device)
        dtype = autocast_dtype(self.config.precision, device)
        with (
            self._threads(),
            torch.no_grad(),
            torch.autocast(device.type, dtype=dtype, enabled=dtype is not None),
        ):
            yield

    @property
    def model(self) -> torch.nn.Module:
        """The up-vector network (:class:`~uprightnet.inference.networks.Networks`)."""
        return self.networks.model

    @property
    def second_model(self) -> torch.nn.Module | None:
        return self.networks.second_model

    @property
    def maps_model(self) -> torch.nn.Module | None:
        return self.networks.maps_model

    @property
    def orientation_model(self) -> torch.nn.Module | None:
        return self.networks.orientation_model

    def load_networks(self, return_maps: bool = False) -> None:
        """Load now every network an estimate asks (each loads on first use otherwise): before
        worker processes are forked to share them."""
        self.networks.load(return_maps)

    def turn_probabilities(
        self,
        rgb: np.ndarray,
        times: dict[str, float] | None = None,
        views: int | None = None,
        centre: np.ndarray | None = None,
        looks: int = 4,
        side: int | None = None,
    ) -> np.ndarray:
        """``(4,)`` probabilities that an ``(H, W, 3)`` uint8 photo is turned by 0-3 counter-clockwise
        quarter-turns: the classifier's answers on ``looks`` turns (4: all; 1: as it is) of each of
        ``views`` (default :attr:`EstimatorConfig.orientation_views`) squares spread along the
        photo's long side (:func:`square_views`), combined as a geometric mean (renormalised), as
        :func:`uprightnet.models.orientation.turn_probabilities` combines the turns. ``centre``:
        the answer already given for the centre square alone (``views=1``), taken as it is rather
        than asked again when an odd number of views includes that square. ``side``: the squares'
        side in pixels (default :attr:`EstimatorConfig.orientation_side`)."""
        if self.config.orientation_model is None:
            raise ValueError("no quarter-turn classifier: set orientation_model")
        t = time.perf_counter()
        side = side or self.config.orientation_side
        chosen = square_views(rgb, views or self.config.orientation_views)
        answers = []
        if centre is not None and len(chosen) % 2 == 1:
            del chosen[len(chosen) // 2]
            answers = [np.asarray(centre, dtype=np.float64)]
        squares = [
            self._input(prepare_image(np.ascontiguousarray(square), side * side, multiple=1))
            for square in chosen
        ]
        if squares:
            batch = np.concatenate(squares)
            mirrored = self.config.orientation_mirror and looks == 4
            if mirrored:  # each square mirrored left to right too (NCHW: the last axis)
                batch = np.concatenate((batch, np.ascontiguousarray(batch[..., ::-1])))
            graph = self.networks.graph("orientation_model", (side, side))
            if graph is not None:
                found = turns_from_logits(graph(turned_looks(batch, looks))["logits"], looks)
            else:
                from uprightnet.models.orientation import turn_probabilities

                model = self.orientation_model
                assert model is not None
                with self._inference():
                    found = turn_probabilities(model, self._tensor(batch), looks).double().cpu().numpy()
            if mirrored:  # a mirror image turned by k is turned by -k: swap 90 and 270 back, and
                # each square's two answers into one (so that every square weighs the same)
                half = len(found) // 2
                logp = np.log(np.maximum(found, 1e-12))
                found = softmax(0.5 * (logp[:half] + logp[half:][:, [0, 3, 2, 1]]))
            answers.append(found)
        probs = np.concatenate([a.reshape(-1, 4) for a in answers])
        combined = softmax(np.log(np.maximum(probs, 1e-12)).mean(0))
        if times is not None:
            times["orientation"] = times.get("orientation", 0.0) + time.perf_counter() - t
        return combined  # type: ignore[no-any-return]

    def _network(
        self,
        rgb: np.ndarray,
        maps: bool,
        times: dict[str, float],
        K: np.ndarray | None = None,
        looks: tuple[bool, ...] = (False,),
        role: str = "model",
    ) -> _NetworkAnswer:
        """The network's up vector, its maps (on request: the network's own, an UprightNet's, else
        those of :attr:`maps_model` for the first network), its quarter-turn probabilities
        ``(4,)`` (``None`` without an orientation head) and its pitch and roll standard deviations
        (``None`` from a network that gives none). ``K``: the photo's
        intrinsics, for a baseline that needs them (else it uses its own or the default FoV), and
        to put the answer of a network that does not take them into their frame
        (:attr:`EstimatorConfig.recentre`).
        ``looks``: one batch of the photo as it is (``False``) or mirrored (``True``); the up
        vector is the mean of their answers, each mirrored back, and the standard deviations the mean
        of theirs; maps and turns come from the first.
        ``role``: which network (:data:`~uprightnet.inference.networks.ROLES`: ``model``, the
        default, or ``second_model``), as a graph where it has one."""
        t = time.perf_counter()
        small = prepare_image(rgb, self.config.network_area, aspect=self.config.network_aspect)
        times["resize"] = times.get("resize", 0.0) + time.perf_counter() - t
        size = (small.shape[1], small.shape[0])
        graph = self.networks.graph(role, size)  # loaded on first use, outside the timings
        model = None if graph is not None else getattr(self, role)
        t = time.perf_counter()
        x0 = self._input(small)
        _, M, _ = mirror(np.eye(3), small.shape[1])
        x = np.concatenate([x0[..., ::-1] if m else x0 for m in looks])
        pred, sigmas = None, None
        if graph is not None:
            answer = graph(x)
            ups, sigmas = answer["up"], answer.get("sigma")
        else:
            assert model is not None
            kwargs = self._intrinsics_input(model, rgb.shape[:2], K, looks, small.shape[1])
            with self._inference():
                pred = model(self._tensor(x), **kwargs)
            ups = torch.nn.functional.normalize(pred.up.double().cpu(), dim=-1).numpy()
            if getattr(pred, "sigma", None) is not None:
                sigmas = pred.sigma.double().cpu().numpy()
        up = _mean_direction(np.stack([M @ u if m else u for u, m in zip(ups, looks, strict=True)]))
        if K is not None and self.config.recentre and not getattr(model, "takes_intrinsics", False):
            K_in = self._input_intrinsics(rgb.shape[:2], K)
            assert K_in is not None  # K is known
            up = centring_rotation(K_in, small.shape[1], small.shape[0]) @ up
        out = None
        if maps and hasattr(pred, "frames"):
            out = {k: getattr(pred, k)[0].float().cpu().numpy() for k in ("frames", "layout", "weights")}
        elif maps and role == "model" and self.maps_model is not None:
            out = self._maps_of(self.maps_model, x0, rgb.shape[:2], K)
        turns = None
        if pred is not None and pred.orientation is not None:
            turns = torch.softmax(pred.orientation[0].double(), 0).cpu().numpy()
        times["network"] = times.get("network", 0.0) + time.perf_counter() - t
        sigma = None if sigmas is None else np.asarray(sigmas, dtype=np.float64).mean(0)
        return _NetworkAnswer(up, out, turns, sigma)

    def _maps_of(
        self, model: torch.nn.Module, x: np.ndarray, size: tuple[int, int], K: np.ndarray | None
    ) -> dict[str, np.ndarray]:
        """An UprightNet's ``frames`` ``(9, h, w)``, ``layout`` and ``weights`` ``(3, h, w)`` for
        the network input ``x`` ``(1, 3, h, w)`` of an ``size = (H, W)`` photo."""
        kwargs = self._intrinsics_input(model, size, K, (False,), x.shape[-1])
        with self._inference():
            frames, layout, weights = model.maps(self._tensor(x), **kwargs)  # type: ignore[operator]
        return {
            k: v[0].float().cpu().numpy()
            for k, v in (("frames", frames), ("layout", layout), ("weights", weights))
        }

    def _intrinsics_input(
        self,
        model: torch.nn.Module,
        size: tuple[int, int],
        K: np.ndarray | None,
        looks: tuple[bool, ...],
        width: int,
    ) -> dict[str, torch.Tensor]:
        """``{"K": (len(looks), 3, 3)}``, the network input's intrinsics (``width`` pixels wide) for
        each look of a ``size = (H, W)`` photo, mirrored for a mirrored look, for a model that takes
        them; ``{}`` for one that does not (or keeps an unknown ``K`` unknown)."""
        K_in = self._input_intrinsics(size, K) if getattr(model, "takes_intrinsics", False) else None
        if K_in is None:
            return {}
        K_t = torch.from_numpy(K_in)[None]
        K_m = mirror(K_t, width)[0]
        return {"K": torch.cat([K_m if m else K_t for m in looks]).float().to(self.config.device)}

    def _mirrored_mean(
        self, rgb: np.ndarray, net: _NetworkAnswer, K: np.ndarray | None, times: dict[str, float]
    ) -> _NetworkAnswer:
        """The network's answer ``net`` for the photo averaged with its answer for the mirror
        image, mirrored back (:attr:`EstimatorConfig.mirror` ``weak``), and with the second
        network's (:meth:`_second_opinion`)."""
        net = net.averaged(self._network(rgb, False, times, K, (True,)))
        return self._second_opinion(rgb, net, K, times)

    def _second_opinion(
        self, rgb: np.ndarray, net: _NetworkAnswer, K: np.ndarray | None, times: dict[str, float]
    ) -> _NetworkAnswer:
        """``net`` (the first network's answer) averaged with the second network's for the photo
        and its mirror image, weighted alike (:attr:`EstimatorConfig.second_model`); ``net``
        without one."""
        if self.config.second_model is None:
            return net
        return net.averaged(self._network(rgb, False, times, K, (False, True), "second_model"))

    def _with_second(
        self, rgb: np.ndarray, net: _NetworkAnswer, K: np.ndarray | None, times: dict[str, float]
    ) -> _NetworkAnswer:
        """``net``, the first network's answer from :meth:`_first_looks`, with the second network's
        averaged in where those looks include the mirror image (asked only once the photo's turn
        is settled: a photo found turned is looked at again upright)."""
        if len(self._first_looks()) == 1:
            return net
        return self._second_opinion(rgb, net, K, times)

    def _first_looks(self) -> tuple[bool, ...]:
        """The network's looks before any line fit (``EstimatorConfig.mirror``)."""
        mode = self.config.mirror
        both = mode == "always" or (mode == "weak" and self.config.method == "network")
        return (False, True) if both else (False,)

    def _camera_aware(self, rgb: np.ndarray) -> bool:
        """Whether the up-vector network takes ``K`` of its input (and finds no field of view of
        its own): never a graph (:mod:`~uprightnet.inference.graphs` exports none of those)."""
        config = self.config
        h, w = rgb.shape[:2]
        size = network_input_size(h, w, config.network_area, aspect=config.network_aspect)
        if self.networks.graph("model", size) is not None:
            return False
        model = self.model
        return bool(getattr(model, "takes_intrinsics", False) and not getattr(model, "predicts_fov", False))

    def default_focal(self, width: int, height: int) -> float:
        """The focal length (pixels) assumed where nothing gives it (``default_fov_deg``)."""
        return focal_from_fov(self.config.default_fov_deg, width, height)

    def _estimated_intrinsics(
        self, prepared: _Prepared, prior: np.ndarray | None, prior_sigma_deg: float
    ) -> np.ndarray | None:
        """``(3, 3)`` centred ``K`` at the focal length the segments of a prepared photo give
        (:func:`~uprightnet.lines.focal.search_focal`, with its line settings and an up-vector
        ``prior`` of ``prior_sigma_deg`` or none), or ``None`` where they give none; the standard
        deviation of its log goes into ``prepared.focal_sigma_log``."""
        assert prepared.segments is not None
        h, w = prepared.rgb.shape[:2]
        config = self.config
        found = search_focal(
            prepared.segments,
            (w, h),
            prior,
            prior_sigma_deg,
            prepared.lines,
            config.focal,
            self.default_focal(w, h),
        )
        if found is None or not (math.isfinite(found.focal) and found.focal > 0):
            return None
        prepared.focal_sigma_log = found.sigma_log
        return intrinsics(found.focal, w, h)

    def _input_intrinsics(self, size: tuple[int, int], K: np.ndarray | None) -> np.ndarray | None:
        """``K`` of the network's input for a ``size = (h, w)`` photo; an unknown ``K`` stays
        unknown for a model that predicts its own field of view, else it is the default's."""
        h, w = size
        if K is None:
            if getattr(self.model, "predicts_fov", False):
                return None
            K = intrinsics(self.default_focal(w, h), w, h)
        return input_intrinsics(K, w, h, self.config.network_area, aspect=self.config.network_aspect)

    def estimate(
        self,
        image: ImageLike,
        K: np.ndarray | torch.Tensor | None = None,
        focal_px: float | None = None,
        fov_deg: float | None = None,
        return_maps: bool = False,
    ) -> Estimate:
        """Estimate the camera's orientation in one photo.

        Args:
            image: a file path (or a :class:`~uprightnet.data.images.LoadedImage`), a PIL image,
                an ``(H, W, 3)`` uint8 array (or floats in [0, 1]), or a
                ``(3, H, W)`` tensor in [0, 1].
            K: ``(3, 3)`` intrinsics of ``image``; or ``focal_px`` (pixels) or ``fov_deg``
                (horizontal field of view), with the principal point at the centre.
            return_maps: keep the network's per-pixel maps in ``Estimate.maps``.

        Raises:
            ImageError: the file cannot be read. ValueError: bad intrinsics or array.
        """
        prepared = self._prepare(image, overlap=self.lines_beside_networks)
        return self._finish(prepared, K, focal_px, fov_deg, return_maps)

    def estimate_iter(
        self,
        images: Iterable[ImageLike],
        K: np.ndarray | torch.Tensor | None = None,
        focal_px: float | None = None,
        fov_deg: float | None = None,
        return_maps: bool = False,
        workers: int = 1,
    ) -> Generator[Estimate | Exception, None, None]:
        """:meth:`estimate` over many images. Yields, in order, an :class:`Estimate` or the
        :class:`ImageError` / ``ValueError`` of an image that could not be used.

        ``workers`` 1: in this process; while the network and the fit run on one image (torch's
        threads), a background thread decodes the next one and finds its segments (OpenCV
        releases the GIL). More: that many forked processes of one thread each
        (:mod:`uprightnet.inference.parallel`; 1.5-2 times the photos a second on two cores),
        where processes can be forked (Linux) and the networks run on the CPU; elsewhere as for 1."""
        from uprightnet.inference.parallel import can_fork, estimate_in_processes

        if workers < 1:
            raise ValueError(f"workers must be at least 1, got {workers!r}")
        if workers > 1 and can_fork() and str(self.config.device).split(":")[0] == "cpu":
            kwargs = {"K": K, "focal_px": focal_px, "fov_deg": fov_deg, "return_maps": return_maps}
            yield from estimate_in_processes(self, images, workers, **kwargs)
            return

        def safe_prepare(image: ImageLike) -> _Prepared | Exception:
            try:
                return self._prepare(image)
            except (ImageError, ValueError) as error:
                return error

        with ThreadPoolExecutor(1) as pool:
            pending: list[Future[_Prepared | Exception]] = []
            iterator = iter(images)
            for image in itertools.islice(iterator, 2):
                pending.append(pool.submit(safe_prepare, image))
            while pending:
                prepared = pending.pop(0).result()
                following = next(iterator, None)
                if following is not None:
                    pending.append(pool.submit(safe_prepare, following))
                if isinstance(prepared, Exception):
                    yield prepared
                    continue
                try:
                    yield self._finish(prepared, K, focal_px, fov_deg, return_maps)
                except (ImageError, ValueError) as error:
                    yield error

    def _prepare(self, image: ImageLike, overlap: bool = False) -> _Prepared:
        """Decode and find the segments (no torch: safe in a worker thread). ``overlap``: find the
        segments in a thread of this estimator's while the caller goes on to the networks
        (OpenCV and ONNX Runtime release the GIL: on two cores LSD's time is hidden);
        :meth:`_Prepared.ready` waits for them."""
        times: dict[str, float] = {}
        t = time.perf_counter()
        rgb, loaded = as_rgb8(image, self.config.max_pixels)
        times["decode"] = time.perf_counter() - t
        prepared = _Prepared(rgb, loaded, None, times, self.config.lines)
        h, w = rgb.shape[:2]
        if self.config.method == "network" or min(w, h) < 8:
            return prepared
        if overlap:
            prepared.pending = self._lines_thread.submit(self._segments, rgb)
            return prepared
        prepared.segments, prepared.lines, times["lines"] = self._segments(rgb)
        return prepared

    def _segments(self, rgb: np.ndarray) -> tuple[np.ndarray, LineConfig, float]:
        """The segments of an ``(H, W, 3)`` uint8 photo, the line fit's settings for them and the
        seconds it took."""
        config = self.config
        h, w = rgb.shape[:2]
        t = time.perf_counter()
        segments = detect_segments(
            rgb, scale=config.lsd_scale, strips=config.lsd_strips, max_pixels=config.lines_max_pixels
        )
        seconds = time.perf_counter() - t
        lines = config.lines
        r = working_scale(w, h, config.lines_max_pixels)
        if r < 1:  # end points found on the photo shrunk by r: r times less accurate in its pixels
            lines = replace(lines, sigma_px=lines.sigma_px / r)
        return segments, lines, seconds

    @contextlib.contextmanager
    def _threads(self) -> Iterator[None]:
        """torch on :attr:`EstimatorConfig.threads` intra-op threads while an estimate runs (set
        back afterwards): its small operations gain nothing from more on a CPU, and stall on a
        busy one."""
        if torch_loaded() is None:  # no torch network has run in this process: nothing to set
            yield
            return
        before = torch.get_num_threads()
        if before == self.config.threads:
            yield
            return
        torch.set_num_threads(self.config.threads)
        try:
            yield
        finally:
            torch.set_num_threads(before)

    @_on_threads
    def _finish(
        self,
        prepared: _Prepared,
        K: np.ndarray | torch.Tensor | None,
        focal_px: float | None,
        fov_deg: float | None,
        return_maps: bool,
    ) -> Estimate:
        config = self.config
        rgb, loaded, times = prepared.rgb, prepared.loaded, dict(prepared.times)
        h, w = rgb.shape[:2]
        Kp, source = given_intrinsics((w, h), K, focal_px, fov_deg, loaded.focal_35mm if loaded else None)
        net: _NetworkAnswer | None = None
        if Kp is None and config.method == "hybrid" and config.estimate_focal:
            if self._camera_aware(rgb) and prepared.ready().segments is not None:
                # a camera-aware network sees K: estimate the focal first, from the segments alone
                Kp = self._estimated_intrinsics(prepared, None, config.level_prior_sigma_deg)
                source = "estimated" if Kp is not None else source
        turned = 0
        probs: np.ndarray | None = None  # the turn decision's (4,) probabilities
        if config.method != "lines" or return_maps:
            net = self._network(rgb, return_maps, times, Kp, self._first_looks())
            exif_turned = loaded is not None and loaded.orientation != 1 and config.trust_exif_orientation
            if config.method != "lines" and config.detect_turns and not exif_turned:
                turned, probs = self._turn_decision(rgb, net.turns, times)
                if not turned and probs is not None:
                    turned = self._line_supported(prepared, probs)
        prepared.ready()
        times.update(prepared.times)
        if turned:
            est = self._turned(prepared, turned, Kp, source, return_maps, times)
        else:
            net = None if net is None else self._with_second(rgb, net, Kp, times)
            est = self._solve(prepared, Kp, source, net, times)
        if probs is not None:
            est.turn_probabilities = probs
            needed = max(config.turn_doubt, config.turn_sure if turned else 0.0)
            est.orientation_doubt = bool(probs[turned] < needed)
            if est.orientation_doubt:
                _doubt_orientation(est, probs)
        est.pixels = prepared.rgb if return_maps else None
        est.exif_orientation = loaded.orientation if loaded is not None else 1
        return est

    def _turn_decision(
        self, rgb: np.ndarray, head: np.ndarray | None, times: dict[str, float]
    ) -> tuple[int, np.ndarray | None]:
        """The quarter-turns to undo (0: none) and the decision's ``(4,)`` probabilities (``None``:
        nothing to decide with), for an ``(H, W, 3)`` photo whose network's own orientation head
        said ``head`` (``None`` without one): the classifier when there is one (with the head,
        weighted), its centre square first and all its views only where that leaves doubt; else
        the head alone; where :attr:`EstimatorConfig.turn_glance` is set, the classifier's one look
        at the centre square first (:func:`glance_decision`)."""
        config = self.config
        if config.orientation_model is None:
            return turn_decision(None, head, config)
        if config.turn_glance is not None:
            glance = self.turn_probabilities(rgb, times, views=1, looks=1, side=config.turn_glance_side)
            settled = glance_decision(glance, head, config)
            if settled is not None:
                return 0, settled
        centre = self.turn_probabilities(rgb, times, views=1)
        views = None
        if config.orientation_views > 1:
            views = functools.partial(self.turn_probabilities, rgb, times, centre=centre)
        return turn_decision(centre, head, config, views)

    def _line_supported(self, prepared: _Prepared, probs: np.ndarray) -> int:
        """:func:`line_supported_turn` for a photo the decision left as stored, its segments
        waited for only where a quarter-turn is likely enough for them to matter."""
        support = self.config.turn_line_support
        if support is None or max(probs[1], probs[3]) < support[1]:
            return 0
        segments = prepared.ready().segments
        if segments is None:
            return 0
        h, w = prepared.rgb.shape[:2]
        return line_supported_turn(probs, axis_line_strength(segments, w, h), self.config)

    def _turned(
        self,
        prepared: _Prepared,
        turned: int,
        Kp: np.ndarray | None,
        source: str,
        return_maps: bool,
        times: dict[str, float],
    ) -> Estimate:
        """The estimate of a photo found turned by ``turned`` quarter-turns: made on the photo
        turned upright, then every quantity turned back into the photo's frame."""
        h, w = prepared.rgb.shape[:2]
        K_up, R, A = quarter_turn(Kp if Kp is not None else np.eye(3), w, h, -turned)
        segments = None if prepared.segments is None else _map_segments(prepared.segments, A)
        upright = _Prepared(
            np.ascontiguousarray(np.rot90(prepared.rgb, -turned)),
            prepared.loaded,
            segments,
            {},
            prepared.lines,
        )
        K_upright = K_up if Kp is not None else None
        net = self._network(upright.rgb, return_maps, times, K_upright, self._first_looks())
        net = self._with_second(upright.rgb, net, K_upright, times)
        est = self._solve(upright, K_upright, source, net, times)
        A_inv = np.linalg.inv(A)
        est.up = R.T @ est.up
        est.pitch, est.roll = (float(a) for a in pitch_roll_from_up(est.up))
        if est.network_up is not None:
            est.network_up = R.T @ est.network_up
        est.K = Kp if Kp is not None else A_inv @ est.K @ R
        if est.segments is not None:
            est.segments = _map_segments(est.segments, A_inv)
        if est.maps is not None:  # back to the photo's pixels; frame vectors into its camera frame
            maps = {k: np.ascontiguousarray(np.rot90(v, turned, axes=(1, 2))) for k, v in est.maps.items()}
            f = maps["frames"]
            maps["frames"] = np.einsum("ij,cjhw->cihw", R.T, f.reshape(3, 3, *f.shape[1:])).reshape(f.shape)
            est.maps = maps
        est.width, est.height, est.turned = w, h, turned
        return est

    def _solve(
        self,
        prepared: _Prepared,
        Kp: np.ndarray | None,
        source: str,
        net: _NetworkAnswer | None,
        times: dict[str, float],
    ) -> Estimate:
        """Intrinsics (estimated when unknown), the line fit with the network's prior, the result."""
        config = self.config
        rgb, loaded, segments = prepared.rgb, prepared.loaded, prepared.segments
        h, w = rgb.shape[:2]
        net_up, maps = (net.up, net.maps) if net is not None else (None, None)
        K_network = Kp  # what the network saw
        estimated = Kp is None or source == "estimated"  # no K: the focal length from the lines
        if config.method == "lines":
            prior, prior_sigma = None, config.level_prior_sigma_deg
        else:
            prior, prior_sigma = net_up, _prior_sigma_deg(net, config, estimated)
        t = time.perf_counter()
        looked = times.get("resize", 0.0) + times.get("network", 0.0)  # a second look is not the solver's
        rests_on_network = config.mirror == "weak" and config.method == "hybrid"
        if Kp is None:
            if segments is not None and config.estimate_focal:
                Kp = self._estimated_intrinsics(prepared, prior, prior_sigma)
            if Kp is not None:
                source = "estimated"
            else:
                Kp, source = intrinsics(self.default_focal(w, h), w, h), "default"
        sigma_log_f = _focal_sigma_log(source, prepared, config)
        if segments is None:
            assert net_up is not None or config.method == "network"
            if rests_on_network and net is not None:
                net = self._mirrored_mean(rgb, net, K_network, times)
                net_up, prior_sigma = net.up, _prior_sigma_deg(net, config, estimated)
            up = net_up if net_up is not None else np.array([0.0, -1.0, 0.0])
            sigma = (math.radians(prior_sigma),) * 2
            own = _pair(None if net is None else net.sigma)
            if config.method == "network" and own is not None:
                sigma = own  # the network's own
            weak, reason = config.method != "network", "" if config.method == "network" else "image too small"
            n_vert, n_vp, used, vertical = 0, 0, None, None
        else:
            lines = _line_config(prepared.lines, net, config)
            fit, used = fit_up(segments, Kp, (w, h), prior, prior_sigma, lines)
            if fit.weak and rests_on_network and net is not None:
                # the estimate rests on the network: ask it about the mirror image too, fit again
                net = self._mirrored_mean(rgb, net, K_network, times)
                net_up = prior = net.up
                prior_sigma = _prior_sigma_deg(net, config, estimated)
                lines = _line_config(prepared.lines, net, config)
                fit, used = fit_up(segments, Kp, (w, h), prior, prior_sigma, lines)
            up = fit.up
            sigma = (float(fit.sigma[0]), float(fit.sigma[1]))
            weak, reason = fit.weak, fit.reason
            rival = fit.rival if fit.doubt else None  # in doubt: weak, and sigma covers the other answer
            if rival is not None:
                weak, reason = True, fit.doubt
            if sigma_log_f and fit.lines_used:  # a focal length not given: the lines' pitch moves with it
                up, sigma = _focal_pitch(up, sigma, sigma_log_f, net, config.focal_pitch)
            if rival is not None:
                sigma = _covering(up, rival, sigma)
            if weak and net is not None and config.method == "hybrid":
                up, sigma = _sure_network(up, sigma, net, config)
            n_vert, n_vp = int(fit.vertical.sum()), len(fit.vanishing)
            vertical = fit.vertical
        looked = times.get("resize", 0.0) + times.get("network", 0.0) - looked
        times["solver"] = time.perf_counter() - t - looked
        pitch, roll = (float(a) for a in pitch_roll_from_up(up))
        return Estimate(
            up=up,
            pitch=pitch,
            roll=roll,
            sigma_pitch=sigma[0],
            sigma_roll=sigma[1],
            K=Kp,
            focal_source=source,
            width=w,
            height=h,
            method=config.method,
            weak=bool(weak),
            reason=reason,
            n_vertical=n_vert,
            n_vanishing=n_vp,
            network_up=net_up,
            network_sigma=_pair(None if net is None else net.sigma),
            segments=used,
            vertical=vertical,
            maps=maps,
            timings=times,
            image=loaded.path if loaded else None,
            focal_sigma_log=sigma_log_f,
        )

    def estimate_many(self, images: Sequence[ImageLike] | torch.Tensor, **kwargs: Any) -> list[Estimate]:
        """:meth:`estimate` for each image (a ``(B, 3, H, W)`` tensor counts as ``B`` images)."""
        if is_tensor(images):
            assert not isinstance(images, Sequence)
            if images.ndim != 4:
                raise ValueError(f"a batch must be (B, 3, H, W), got {tuple(images.shape)}")
            images = list(images)
        return [self.estimate(im, **kwargs) for im in images]


def _doubt_orientation(est: Estimate, probs: np.ndarray) -> None:
    """An estimate whose orientation is in doubt is weak, and its roll's sigma covers the next
    likeliest orientation (a quarter-turn away: 90 deg; upside down: 180 deg)."""
    other = max((k for k in range(4) if k != est.turned), key=lambda k: probs[k])
    quarters = min((other - est.turned) % 4, (est.turned - other) % 4)
    est.sigma_roll = max(est.sigma_roll, quarters * math.pi / 2)
    est.weak = True
    est.reason = "; ".join(r for r in (est.reason, est.orientation_note) if r)


def _pair(values: np.ndarray | None) -> tuple[float, float] | None:
    """``(2,)`` numbers as a pair of floats (``None`` stays ``None``)."""
    return None if values is None else (float(values[0]), float(values[1]))


def _from_network_sigma(
    net: _NetworkAnswer | None, scale: float | None, bounds: tuple[float, float]
) -> float | None:
    """``scale`` times the RMS of the network's pitch and roll sigmas, in degrees, within
    ``bounds``; ``None`` where ``scale`` is unset or the network gives no sigma."""
    if scale is None or net is None or net.sigma is None:
        return None
    rms = math.degrees(_rms(net.sigma))
    lo, hi = bounds
    return min(max(scale * rms, lo), hi)


def _prior_sigma_deg(net: _NetworkAnswer | None, config: EstimatorConfig, estimated: bool = False) -> float:
    """The width (degrees) of the network's answer as the line fit's prior: from the network's
    sigma where :attr:`EstimatorConfig.network_prior_scale` is set, or where the focal length is
    ``estimated`` :attr:`EstimatorConfig.network_prior_scale_estimated` (:func:`_from_network_sigma`,
    within :attr:`EstimatorConfig.network_prior_range_deg`); else
    :attr:`EstimatorConfig.prior_sigma_deg`."""
    scale = config.network_prior_scale
    if estimated and config.network_prior_scale_estimated is not None:
        scale = config.network_prior_scale_estimated
    width = _from_network_sigma(net, scale, config.network_prior_range_deg)
    return config.prior_sigma_deg if width is None else width


def _line_config(lines: LineConfig, net: _NetworkAnswer | None, config: EstimatorConfig) -> LineConfig:
    """The line fit's settings for one photo: where :attr:`EstimatorConfig.network_range_scale` is
    set, the reach of its hypotheses around the prior and its wide gate (``max_from_prior_deg``,
    ``gate_deg``) from the network's sigma (:func:`_from_network_sigma`, within
    :attr:`EstimatorConfig.network_range_deg`); else ``lines`` as they are."""
    reach = _from_network_sigma(net, config.network_range_scale, config.network_range_deg)
    return lines if reach is None else replace(lines, max_from_prior_deg=reach, gate_deg=reach)


def _focal_sigma_log(source: str, prepared: _Prepared, config: EstimatorConfig) -> float | None:
    """The standard deviation of the log of the focal length used, by its ``source``: 0 where
    given, the search's where estimated, the spread of the search's range where assumed
    (:meth:`~uprightnet.lines.focal.FocalSearch.spread_log`); ``None`` (unknown) from EXIF."""
    if source == "given":
        return 0.0
    if source == "estimated":
        return prepared.focal_sigma_log
    return config.focal.spread_log() if source == "default" else None


def _focal_pitch(
    up: np.ndarray,
    sigma: tuple[float, float],
    sigma_log_f: float,
    net: _NetworkAnswer | None,
    mode: str,
) -> tuple[np.ndarray, tuple[float, float]]:
    """A line-based ``(3,)`` answer ``up`` and its pitch and roll ``sigma`` (radians) made at a
    focal length not given (estimated or assumed) whose log has the standard deviation
    ``sigma_log_f``, as :attr:`EstimatorConfig.focal_pitch` says (``mode``)."""
    if mode == "off":
        return up, sigma
    lines_sigma = math.hypot(sigma[0], float(pitch_focal_sensitivity(up)) * sigma_log_f)
    if mode == "sigma" or net is None or net.sigma is None or not net.sigma[0] > 0:
        return up, (lines_sigma, sigma[1])
    pitch, roll = (float(a) for a in pitch_roll_from_up(up))
    net_pitch, net_sigma = float(pitch_roll_from_up(net.up)[0]), float(net.sigma[0])
    w = net_sigma**2 / (net_sigma**2 + lines_sigma**2)  # the lines' share
    fused = w * pitch + (1 - w) * net_pitch
    fused_sigma = lines_sigma * net_sigma / math.hypot(lines_sigma, net_sigma)
    return up_from_pitch_roll(np.float64(fused), np.float64(roll)), (fused_sigma, sigma[1])


def _covering(up: np.ndarray, rival: np.ndarray, sigma: tuple[float, float]) -> tuple[float, float]:
    """The standard deviations ``sigma`` of pitch and roll (radians) of the ``(3,)`` answer ``up``,
    grown to at least its pitch and roll differences from the ``(3,)`` ``rival`` answer."""
    (p, r), (p2, r2) = (pitch_roll_from_up(np.asarray(v, dtype=np.float64)) for v in (up, rival))
    droll = math.remainder(float(r - r2), 2 * math.pi)
    return max(sigma[0], abs(float(p - p2))), max(sigma[1], abs(droll))


def _rms(values: Sequence[float] | np.ndarray) -> float:
    """The root mean square of a pitch and roll pair of standard deviations (same unit)."""
    return math.sqrt(float(np.mean(np.square(values))))


def _sure_network(
    up: np.ndarray, sigma: tuple[float, float], net: _NetworkAnswer, config: EstimatorConfig
) -> tuple[np.ndarray, tuple[float, float]]:
    """A weak hybrid answer ``(3,)`` ``up`` with pitch and roll sigmas ``sigma`` (radians), or the
    network's answer ``net`` with its own sigmas grown to cover ``up``, where the network is surer
    (:attr:`EstimatorConfig.sure_network_deg`)."""
    own = _pair(net.sigma)
    if config.sure_network_deg is None or own is None:
        return up, sigma
    if _rms(own) < math.radians(config.sure_network_deg) and _rms(own) < _rms(sigma):
        return net.up, _covering(net.up, up, own)
    return up, sigma


def _mean_direction(ups: np.ndarray) -> np.ndarray:
    """The mean direction of ``(N, 3)`` unit vectors (the first, should they cancel out)."""
    total = ups.sum(0)
    norm = float(np.linalg.norm(total))
    return total / norm if norm > 1e-6 else ups[0]


def _map_segments(segments: np.ndarray, A: np.ndarray) -> np.ndarray:
    """``(N, 4)`` segments' end points through the affine pixel map ``A`` ``(3, 3)``."""
    ends = segments.reshape(-1, 2) @ A[:2, :2].T + A[:2, 2]
    return ends.reshape(-1, 4).astype(segments.dtype)


@functools.lru_cache(maxsize=4)
def _default_estimator(method: str, model: str | None, device: str) -> Estimator:
    return Estimator(EstimatorConfig(method=method, model=model, device=device))  # type: ignore[arg-type]


def estimate(
    image: ImageLike,
    K: np.ndarray | torch.Tensor | None = None,
    focal_px: float | None = None,
    fov_deg: float | None = None,
    method: Method = "hybrid",
    model: str | None = None,
    device: str = "cpu",
    return_maps: bool = False,
) -> Estimate | list[Estimate]:
    """One call: the :class:`Estimate` of a photo (a list for a ``(B, 3, H, W)`` batch).

    ``uprightnet.estimate("photo.jpg").pitch_deg``. The estimator (and its network) is cached per
    ``(method, model, device)``; use :class:`Estimator` for control over every setting.
    """
    estimator = _default_estimator(method, model, device)
    if is_tensor(image) and image.ndim == 4:  # type: ignore[union-attr]
        return estimator.estimate_many(
            image, K=K, focal_px=focal_px, fov_deg=fov_deg, return_maps=return_maps
        )
    return estimator.estimate(image, K=K, focal_px=focal_px, fov_deg=fov_deg, return_maps=return_maps)
