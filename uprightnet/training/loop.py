"""The training loop: one step, one evaluation, one checkpoint at a time; exact resume; DDP.

Data order: epoch ``e`` visits a permutation drawn from ``(seed, e)``, in global batches of
``optim.batch_size``; under ``torchrun`` each of the ``W`` processes takes its ``1/W`` slice of every
global batch, so the gradients DDP averages are those of the whole global batch. A checkpoint
records the epoch and the batch reached, with the model, the optimiser and the RNG state, so a
killed run resumes exactly where it stopped (``last.pt`` in the run folder is picked up by running
the same command again).

What is learnt: UprightNet's losses or a baseline's own (:func:`compute_losses`), plus the
quarter-turn cross-entropy on turned squares when ``loss.turns > 0``; a quarter-turn classifier
alone (``model.head=orientation``) learns from that term only, and its ``best.pt`` is the epoch of
the highest validation turn accuracy (:func:`validation_score`).
"""

from __future__ import annotations

import logging
import math
import os
import time
from collections.abc import Iterator
from contextlib import nullcontext
from pathlib import Path
from typing import Any

import torch
import torch.distributed as dist
from torch import Tensor
from torch.utils.data import DataLoader, Sampler

from uprightnet.checkpoints import load_checkpoint, save_checkpoint
from uprightnet.config import to_dict
from uprightnet.data.datasets import TrainView, open_source
from uprightnet.data.synthetic.dataset import worker_init
from uprightnet.geometry import angular_error, frames_to_frame_map, layout_from_frames, surface_frames
from uprightnet.models import build_model
from uprightnet.models.baselines import BaselinePrediction, baseline_losses
from uprightnet.models.uprightnet import Prediction
from uprightnet.precision import autocast_dtype
from uprightnet.training.config import TrainConfig
from uprightnet.training.losses import frame_loss, gradient_loss, orientation_loss
from uprightnet.training.run_folder import RunLock, RunLockedError, TensorBoard, append_csv, truncate_csv
from uprightnet.training.turns import turned_squares

__all__ = ["EpochBatches", "RunLockedError", "Trainer", "compute_losses", "validation_score"]

log = logging.getLogger(__name__)


class EpochBatches(Sampler[list[int]]):
    """This process's share of each global batch of epoch ``epoch``, from batch ``start`` on."""

    def __init__(
        self, n: int, global_batch: int, rank: int, world: int, seed: int, epoch: int, start: int = 0
    ):
        if global_batch % world:
            raise ValueError(f"batch_size {global_batch} must be divisible by the {world} processes")
        self.n, self.global_batch, self.rank, self.world = n, global_batch, rank, world
        self.seed, self.epoch, self.start = seed, epoch, start

    def __len__(self) -> int:
        return max(0, self.n // self.global_batch - self.start)

    def __iter__(self) -> Iterator[list[int]]:
        g = torch.Generator().manual_seed(self.seed * 100003 + self.epoch)
        perm = torch.randperm(self.n, generator=g).tolist()
        per_rank = self.global_batch // self.world
        for b in range(self.start, self.n // self.global_batch):
            lo = b * self.global_batch + self.rank * per_rank
            yield perm[lo : lo + per_rank]


def ground_truth(batch: dict[str, Tensor]) -> tuple[Tensor, Tensor]:
    """Camera-frame surface frames ``(B, 9, H, W)`` and layout vectors ``(B, 3, H, W)`` from the
    normals and the up vector (the conventions' tangent rule)."""
    up = batch["up"][:, None, None, :]
    frames = surface_frames(batch["normals"].permute(0, 2, 3, 1), up)  # (B, H, W, 3, 3)
    layout = layout_from_frames(frames, up).permute(0, 3, 1, 2)
    return frames_to_frame_map(frames), layout


def validation_score(metrics: dict[str, float]) -> float:
    """What ``best.pt`` keeps the lowest of: the mean angular error (degrees), or for a
    quarter-turn classifier alone its error rate."""
    if "val_angle_mean_deg" in metrics:
        return metrics["val_angle_mean_deg"]
    return 1.0 - metrics["val_turn_acc"]


def compute_losses(
    pred: Prediction | BaselinePrediction, batch: dict[str, Tensor], config: TrainConfig
) -> dict[str, Tensor]:
    """UprightNet's losses (the paper's three, weighted by ``config.loss``), or a baseline's own."""
    if isinstance(pred, BaselinePrediction):
        size = (batch["image"].shape[-1], batch["image"].shape[-2])
        return baseline_losses(pred, batch["up"].float(), batch["K"].float(), size)
    frames_gt, layout_gt = ground_truth(batch)
    mask = batch["mask"]
    lc = config.loss
    rep = config.model.representation
    pose = orientation_loss(pred.up.float(), batch["up"].float())
    frame = frame_loss(pred.frames, frames_gt, pred.layout, layout_gt, mask, lc.camera_frame, lc.layout, rep)
    grad = gradient_loss(
        pred.frames, frames_gt, pred.layout, layout_gt, mask, lc.scales, lc.camera_frame, lc.layout, rep
    )
    total = lc.pose * pose + lc.frame * frame + lc.gradient * grad
    return {"loss": total, "pose": pose, "frame": frame, "grad": grad}


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    return torch.device(name)


class Trainer:
    """Trains :class:`UprightNet` as ``config`` says; ``fit()`` runs (or resumes) the whole run."""

    def __init__(self, config: TrainConfig, rank: int = 0, world: int = 1) -> None:
        self.config, self.rank, self.world = config, rank, world
        self.device = resolve_device(config.device)
        if world > 1 and self.device.type == "cuda":
            self.device = torch.device("cuda", int(os.environ.get("LOCAL_RANK", 0)))
        torch.manual_seed(config.seed)
        model = build_model(config.model)
        if world > 1 and config.model.norm == "batch":
            if self.device.type == "cuda":
                model = torch.nn.SyncBatchNorm.convert_sync_batchnorm(model)
            else:
                log.warning(
                    "batch norm statistics are per process on CPU (SyncBatchNorm needs GPUs); "
                    "use model.norm=group for results equal to one process"
                )
        self.amp = autocast_dtype(config.precision, self.device, training=True)
        memory_format = torch.channels_last if self.amp is not None else torch.contiguous_format
        self.model = model.to(self.device).to(memory_format=memory_format)  # type: ignore[call-overload]
        self.net: torch.nn.Module = self.model
        if world > 1:
            ids = [self.device.index] if self.device.type == "cuda" else None
            self.net = torch.nn.parallel.DistributedDataParallel(self.model, device_ids=ids)
        opt = config.optim
        if opt.optimizer == "sgd":
            self.optimizer: torch.optim.Optimizer = torch.optim.SGD(
                self.model.parameters(), lr=opt.lr, momentum=0.9, weight_decay=opt.weight_decay
            )
        else:
            self.optimizer = torch.optim.Adam(
                self.model.parameters(), lr=opt.lr, weight_decay=opt.weight_decay
            )
        self.scaler = torch.amp.GradScaler(enabled=self.amp == torch.float16 and self.device.type == "cuda")
        size = (config.data.width, config.data.height)
        self.train_set = TrainView(
            open_source(config.data.train, config.data),
            size,
            config.data.fov_crop,
            config.seed,
            config.data.fov_crop_centered,
            config.data.mirror,
            config.data.photometric,
        )
        self.val_set = None
        if config.data.val is not None:
            self.val_set = TrainView(open_source(config.data.val, config.data), size, None, config.seed)
        self.steps_per_epoch = len(self.train_set) // config.optim.batch_size
        if self.steps_per_epoch == 0:
            raise ValueError(
                f"the training set has {len(self.train_set)} samples, fewer than one batch of "
                f"{config.optim.batch_size}"
            )
        self.step, self.epoch, self.batch_in_epoch = 0, 0, 0
        self.best_val = math.inf
        self.out = Path(config.out)

    # ---------------------------------------------------------------- pieces

    def lr_at(self, step: int) -> float:
        epoch = step // self.steps_per_epoch
        return self.config.optim.lr * 0.5 ** (epoch // max(self.config.optim.lr_half_every, 1))

    def autocast(self) -> Any:
        """The run's mixed-precision context (``precision``; a no-op in float32)."""
        if self.amp is None:
            return nullcontext()
        return torch.autocast(self.device.type, dtype=self.amp)

    def to_device(self, batch: dict[str, Any]) -> dict[str, Any]:
        """A loader's batch on the run's device (images channels-last under mixed precision)."""
        out = {
            k: v.to(self.device, non_blocking=True) if isinstance(v, Tensor) else v for k, v in batch.items()
        }
        if self.amp is not None:
            out["image"] = out["image"].contiguous(memory_format=torch.channels_last)
        return out

    def _forward(self, net: torch.nn.Module, batch: dict[str, Any]) -> Prediction | BaselinePrediction:
        if getattr(self.model, "takes_intrinsics", False):  # a baseline, or a camera-aware network
            return net(batch["image"], K=batch["K"])  # type: ignore[no-any-return]
        return net(batch["image"])  # type: ignore[no-any-return]

    def train_step(self, batch: dict[str, Any]) -> dict[str, float]:
        """One optimisation step on one (per-process) batch; returns the losses as floats."""
        self.net.train()
        for group in self.optimizer.param_groups:
            group["lr"] = self.lr_at(self.step)
        batch = self.to_device(batch)
        classifier = self.config.model.classifier  # no up vector: turned squares only
        pred = None
        if classifier:
            losses = {"loss": torch.zeros((), device=self.device)}
        else:
            with self.autocast():
                pred = self._forward(self.net, batch)
            losses = compute_losses(pred, batch, self.config)
        turn_acc = None
        if self.config.loss.turns > 0:
            # the same graph and one backward: every weight's gradient is accumulated once (DDP-safe)
            images = batch["image"] if classifier else batch["image"][: max(1, batch["image"].shape[0] // 2)]
            squares, turns = turned_squares(images, augment=classifier, mix=self.config.data.turn_mix)
            with self.autocast():  # the classifier through its (DDP) wrapper: a square is its centre
                logits = self.net(squares).orientation if classifier else self.model.turn_logits(squares)  # type: ignore[operator]
            turns = turns.to(logits.device)
            losses["turn"] = torch.nn.functional.cross_entropy(logits.float(), turns)
            losses["loss"] = losses["loss"] + self.config.loss.turns * losses["turn"]
            turn_acc = float((logits.argmax(1) == turns).float().mean())
        self.optimizer.zero_grad(set_to_none=True)
        self.scaler.scale(losses["loss"]).backward()
        self.scaler.step(self.optimizer)
        self.scaler.update()
        self.step += 1
        out = {k: float(v.detach()) for k, v in losses.items()}
        if pred is not None:
            with torch.no_grad():
                err = angular_error(pred.up.detach().float(), batch["up"].float())
                out["angle_deg"] = float(torch.rad2deg(err).mean())
        if turn_acc is not None:
            out["turn_acc"] = turn_acc
        return out

    @torch.no_grad()
    def evaluate(self) -> dict[str, float]:
        """Angular errors on (up to ``val_limit`` samples of) the validation set."""
        if self.val_set is None:
            return {}
        self.model.eval()
        n = min(len(self.val_set), self.config.data.val_limit)
        subset = torch.utils.data.Subset(self.val_set, range(self.rank, n, self.world))
        loader = DataLoader(
            subset,
            batch_size=self.config.optim.batch_size,
            num_workers=self.config.data.workers,
            worker_init_fn=worker_init,
        )
        errors, hits = [], []
        classifier = self.config.model.classifier
        for i, batch in enumerate(loader):
            batch = self.to_device(batch)
            if not classifier:
                with self.autocast():
                    pred = self._forward(self.model, batch)
                errors.append(torch.rad2deg(angular_error(pred.up.float(), batch["up"].float())).cpu())
            if getattr(self.model, "orientation", None) is not None:
                # the head's accuracy on every turn of centred squares: the same ones each time
                b = batch["image"].shape[0]
                squares, turns = turned_squares(batch["image"], (torch.arange(b) + i) % 4)
                with self.autocast():
                    logits = self.model.turn_logits(squares)  # type: ignore[operator]
                hits.append((logits.argmax(1).cpu() == turns).float())
        metrics: dict[str, float] = {}
        if not classifier:
            err = torch.cat(errors) if errors else torch.zeros(0)
            if self.world > 1:
                gathered: list[Any] = [None] * self.world
                dist.all_gather_object(gathered, err)
                err = torch.cat(gathered)
            metrics["val_angle_mean_deg"] = float(err.mean())
            metrics["val_angle_median_deg"] = float(err.median())
            metrics["val_n"] = len(err)
        if hits:
            metrics["val_turn_acc"] = float(torch.cat(hits).mean())  # this process's share
        return metrics

    def state(self) -> dict[str, Any]:
        return {
            "config": to_dict(self.config),
            "model_config": to_dict(self.config.model),
            "model": self.model.state_dict(),
            "optimizer": self.optimizer.state_dict(),
            "scaler": self.scaler.state_dict(),
            "step": self.step,
            "epoch": self.epoch,
            "batch_in_epoch": self.batch_in_epoch,
            "best_val": self.best_val,
            "torch_rng": torch.get_rng_state(),
        }

    def save(self, name: str = "last.pt") -> None:
        if self.rank == 0:
            save_checkpoint(self.out / name, self.state())

    def load(self, path: str | Path) -> None:
        state = load_checkpoint(path, map_location=self.device)
        if state["model_config"] != to_dict(self.config.model):
            raise ValueError(
                f"{path} was trained with model {state['model_config']}, not {to_dict(self.config.model)}; "
                "use another run folder"
            )
        self.model.load_state_dict(state["model"], strict=True)
        self.optimizer.load_state_dict(state["optimizer"])
        self.scaler.load_state_dict(state["scaler"])
        self.step, self.epoch = int(state["step"]), int(state["epoch"])
        self.batch_in_epoch, self.best_val = int(state["batch_in_epoch"]), float(state["best_val"])
        torch.set_rng_state(state["torch_rng"].cpu())
        changed = _changed_keys(state.get("config", {}), to_dict(self.config))
        if changed:
            log.warning(
                "resuming %s with settings that differ from the run's: %s (new values apply from step %d)",
                path,
                "; ".join(changed),
                self.step,
            )

    def init_from(self, name: str) -> None:
        """Weights from a checkpoint or registry model; keys it lacks must be new heads (an orientation,
        a spatial or an uncertainty head: they start as built)."""
        from uprightnet.checkpoints import dequantize
        from uprightnet.registry import resolve

        path = resolve(name)
        state = dequantize(load_checkpoint(path, map_location="cpu")["model"])
        try:
            result = self.model.load_state_dict(state, strict=False)
        except RuntimeError as error:  # shapes that differ
            first = str(error).strip().splitlines()[-1].strip()
            raise ValueError(f"{path}: its weights do not fit this model ({first})") from None
        # the orientation, spatial and uncertainty heads (the spatial one's log_scale is under spatial.)
        new_heads = ("orientation.", "reduce.", "spatial.", "heads.log_scale.")
        if result.unexpected_keys or any(not k.startswith(new_heads) for k in result.missing_keys):
            raise ValueError(
                f"{path}: its weights do not fit this model (missing {result.missing_keys[:3]}, "
                f"unexpected {result.unexpected_keys[:3]})"
            )
        new = sorted({k.split(".")[0] for k in result.missing_keys})
        log.info("started from the weights of %s%s", path, f" (new: {', '.join(new)})" * bool(new))

    # ---------------------------------------------------------------- the run

    def fit(self) -> dict[str, float]:
        self.out.mkdir(parents=True, exist_ok=True)
        with RunLock(self.out, enabled=self.rank == 0):
            return self._fit()

    def _fit(self) -> dict[str, float]:
        cfg = self.config
        if self.rank == 0:
            for stale in self.out.glob(".*.tmp*"):  # a save that was killed half-way
                stale.unlink(missing_ok=True)
        if (self.out / "last.pt").exists():
            self.load(self.out / "last.pt")
            log.info(
                "resumed from %s at step %d (epoch %d, batch %d)",
                self.out / "last.pt",
                self.step,
                self.epoch,
                self.batch_in_epoch,
            )
        else:
            if cfg.init is not None:
                self.init_from(cfg.init)
            if self.rank == 0:
                import yaml

                (self.out / "config.yaml").write_text(yaml.safe_dump(to_dict(cfg), sort_keys=False))
        if self.rank == 0:  # rows logged after the checkpoint we resume from are logged again
            for name in ("train.csv", "val.csv"):
                truncate_csv(self.out / name, self.step)
        writer = (
            TensorBoard(self.out, purge_step=self.step + 1 if self.step else None) if self.rank == 0 else None
        )
        max_steps = (
            cfg.optim.max_steps
            if cfg.optim.max_steps is not None
            else cfg.optim.epochs * self.steps_per_epoch
        )
        last: dict[str, float] = {}
        while self.epoch < cfg.optim.epochs and self.step < max_steps:
            self.train_set.set_epoch(self.epoch)
            sampler = EpochBatches(
                len(self.train_set),
                cfg.optim.batch_size,
                self.rank,
                self.world,
                cfg.seed,
                self.epoch,
                self.batch_in_epoch,
            )
            loader = DataLoader(
                self.train_set,
                batch_sampler=sampler,
                num_workers=cfg.data.workers,
                worker_init_fn=worker_init,
            )
            bar = _progress(loader, cfg.progress and self.rank == 0, self.epoch, len(sampler))
            t0 = time.perf_counter()
            for batch in bar:
                last = self.train_step(batch)
                self.batch_in_epoch += 1
                if self.rank == 0 and (self.step % cfg.log_every == 0 or self.step == 1):
                    row = {
                        "step": self.step,
                        "epoch": self.epoch,
                        "lr": self.lr_at(self.step - 1),
                        **last,
                        "sec_per_step": (time.perf_counter() - t0) / max(self.batch_in_epoch, 1),
                    }
                    append_csv(self.out / "train.csv", row)
                    if writer:
                        writer.scalars("train", row, self.step)
                    if hasattr(bar, "set_postfix"):
                        shown = {"loss": last["loss"], "angle": last.get("angle_deg")}
                        shown["turns"] = last.get("turn_acc")
                        bar.set_postfix({k: f"{v:.3f}" for k, v in shown.items() if v is not None})
                if self.step % cfg.checkpoint_every == 0:
                    self.save()
                if self.step >= max_steps:
                    break
            if self.batch_in_epoch >= self.steps_per_epoch:
                self.epoch, self.batch_in_epoch = self.epoch + 1, 0
                metrics = self.evaluate()
                if metrics and self.rank == 0:
                    append_csv(self.out / "val.csv", {"step": self.step, "epoch": self.epoch, **metrics})
                    if writer:
                        writer.scalars("val", metrics, self.step)
                    score = validation_score(metrics)
                    if score < self.best_val:
                        self.best_val = score
                        self.save("best.pt")
                    last.update(metrics)
            self.save()
        if writer:
            writer.close()
        return last


def _progress(loader: DataLoader, enabled: bool, epoch: int, total: int) -> Any:
    if not enabled:
        return loader
    from tqdm import tqdm

    return tqdm(loader, total=total, desc=f"epoch {epoch}", unit="step", leave=False)


def _changed_keys(old: dict[str, Any], new: dict[str, Any], prefix: str = "") -> list[str]:
    """``key: old -> new`` for every leaf that differs between two config dicts (not the display
    setting ``progress``)."""
    out = []
    for key in sorted((set(old) | set(new)) - {"progress"}):
        a, b = old.get(key), new.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            out += _changed_keys(a, b, f"{prefix}{key}.")
        elif a != b and not (
            isinstance(a, list | tuple) and isinstance(b, list | tuple) and list(a) == list(b)
        ):
            out.append(f"{prefix}{key}: {a!r} -> {b!r}")
    return out
