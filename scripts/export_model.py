"""Turn a training checkpoint into the shipped model: float16 weights, config and provenance only.

Run: ``python scripts/export_model.py runs/cpu/best.pt uprightnet/weights/uprightnet-synthetic-r18.pt``.
The result loads with ``uprightnet.registry.load_model`` (``weights_only=True``, ``strict=True``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from uprightnet.training.checkpoint import load_checkpoint, save_checkpoint


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("checkpoint")
    parser.add_argument("out")
    parser.add_argument("--note", default="", help="free text stored with the model (what it was trained on)")
    args = parser.parse_args()
    state = load_checkpoint(args.checkpoint)
    weights = {k: v.half() if v.is_floating_point() else v for k, v in state["model"].items()}
    save_checkpoint(
        args.out,
        {
            "model": weights,
            "model_config": state["model_config"],
            "config": state["config"],
            "step": state["step"],
            "epoch": state["epoch"],
            "best_val": state.get("best_val"),
            "note": args.note,
        },
    )
    size = Path(args.out).stat().st_size / 2**20
    print(f"{args.out}: {size:.1f} MiB, step {state['step']}, epoch {state['epoch']}")
    torch.load(args.out, weights_only=True)  # loads safely


if __name__ == "__main__":
    main()
