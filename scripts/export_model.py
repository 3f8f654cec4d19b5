"""Turn a training checkpoint into the shipped model: float16 weights, config and provenance only.

Run: ``python scripts/export_model.py runs/cpu/best.pt uprightnet/weights/uprightnet-synthetic-r18.pt``.
The result loads with ``uprightnet.registry.load_model`` (``weights_only=True``, ``strict=True``).
"""

from __future__ import annotations

import argparse
from pathlib import Path

import torch

from uprightnet.checkpoints import load_checkpoint, save_checkpoint


def quantize_int8(state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """Convolution and linear weights (4-d or 2-d, 4096+ values) as int8 with one float32 scale per
    output channel: ``KEY`` -> ``KEY.int8`` and ``KEY.scale`` (see ``uprightnet.checkpoints.dequantize``)."""
    out: dict[str, torch.Tensor] = {}
    for key, value in state.items():
        if value.is_floating_point() and value.ndim in (2, 4) and value.numel() >= 4096:
            flat = value.float().reshape(value.shape[0], -1)
            scale = (flat.abs().amax(1) / 127).clamp_min(1e-12)
            out[key + ".int8"] = (
                torch.round(flat / scale[:, None]).clamp(-127, 127).to(torch.int8).reshape(value.shape)
            )
            out[key + ".scale"] = scale
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("checkpoint")
    parser.add_argument("out")
    parser.add_argument("--note", default="", help="free text stored with the model (what it was trained on)")
    parser.add_argument(
        "--int8",
        action="store_true",
        help="large weights as int8 with per-channel scales (half the size of fp16)",
    )
    parser.add_argument("--gzip", action="store_true", help="gzip the file (a tenth smaller; loads as it is)")
    args = parser.parse_args()
    state = load_checkpoint(args.checkpoint)
    weights = {k: v.half() if v.is_floating_point() else v for k, v in state["model"].items()}
    if args.int8:
        quantized = quantize_int8(state["model"])
        for key in [k[: -len(".int8")] for k in quantized if k.endswith(".int8")]:
            del weights[key]
        weights.update(quantized)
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
        compress=args.gzip,
    )
    size = Path(args.out).stat().st_size / 2**20
    print(f"{args.out}: {size:.1f} MiB, step {state['step']}, epoch {state['epoch']}")
    load_checkpoint(args.out)  # loads safely (weights_only=True)


if __name__ == "__main__":
    main()
