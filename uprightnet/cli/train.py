"""``uprightnet train CONFIG.yaml [key.sub=value ...]``: train UprightNet (resumable, DDP-ready).

Examples::

    uprightnet train configs/cpu.yaml data.train=/data/synth_train optim.epochs=10
    torchrun --nproc-per-node 4 -m uprightnet.cli.main train configs/paper.yaml \\
        data.train=interiornet:/data/InteriorNet

Running the same command again after an interruption resumes from ``OUT/last.pt``.
"""

from __future__ import annotations

import argparse
import logging
import os
from typing import Any

from uprightnet.cli.common import CliError, verb_parser

log = logging.getLogger(__name__)


def add_parser(sub: Any) -> None:
    p = verb_parser(sub, "train", "train a model from a YAML config", __doc__)
    p.add_argument("config", help="YAML preset (see configs/)")
    p.add_argument("overrides", nargs="*", help="key.sub=value overrides, e.g. optim.lr=1e-4")
    p.set_defaults(run=run)


def load_train_config(path: str, overrides: list[str]) -> Any:
    from uprightnet.config import ConfigError, apply_overrides, from_dict, load_yaml
    from uprightnet.training.config import TrainConfig

    preset = load_yaml(path)
    if not preset and not any(o.split("=", 1)[0].split(".")[0] == "data" for o in overrides):
        # a run of every default, into runs/default, is never what an empty file meant
        raise ConfigError(
            f"{path} sets nothing: a run needs at least its data (data.train=...; see configs/)"
        )
    return from_dict(TrainConfig, apply_overrides(preset, overrides))


def run(args: argparse.Namespace) -> int:
    import torch
    import torch.distributed as dist

    from uprightnet.config import ConfigError
    from uprightnet.data.manifest import ManifestError
    from uprightnet.training.loop import RunLockedError, Trainer

    try:
        config = load_train_config(args.config, args.overrides)
    except ConfigError as error:
        raise CliError(str(error)) from None
    world = int(os.environ.get("WORLD_SIZE", "1"))
    rank = int(os.environ.get("RANK", "0"))
    if world > 1:
        backend = "nccl" if torch.cuda.is_available() and config.device != "cpu" else "gloo"
        dist.init_process_group(backend)
    try:
        trainer = Trainer(config, rank=rank, world=world)
        metrics = trainer.fit()
    except (ManifestError, FileNotFoundError, ValueError, RunLockedError) as error:
        raise CliError(str(error)) from None
    except OSError as error:  # an out= that cannot be written, a full disk
        raise CliError(f"cannot write the run folder {config.out}: {error.strerror or error}") from None
    finally:
        if world > 1 and dist.is_initialized():
            dist.destroy_process_group()
    if rank == 0:
        shown = ", ".join(f"{k} {v:.3f}" for k, v in metrics.items() if isinstance(v, float))
        print(f"{config.out}: step {trainer.step}, epoch {trainer.epoch}; {shown}")
    return 0
