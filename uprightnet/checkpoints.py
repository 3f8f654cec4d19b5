"""Checkpoints: written atomically (write, then rename), read with ``weights_only=True``; a
gzip-compressed checkpoint (``compress=True``: the shipped models, a tenth smaller) reads alike;
stored int8 / float16 weights back to float32 (:func:`dequantize`). Below training and the
registry, which both read checkpoints."""

from __future__ import annotations

import gzip
import io
from pathlib import Path
from typing import Any

import torch

from uprightnet.io import atomic_write

FORMAT = 1
GZIP_MAGIC = b"\x1f\x8b"


def save_checkpoint(path: str | Path, state: dict[str, Any], compress: bool = False) -> None:
    """Write ``state`` (tensors, dicts, lists, numbers, strings) to ``path`` atomically, gzipped
    with ``compress``."""
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    full = {"format": FORMAT, **state}

    def write(tmp: Path) -> None:
        if not compress:
            torch.save(full, tmp)
            return
        buffer = io.BytesIO()
        torch.save(full, buffer)
        tmp.write_bytes(gzip.compress(buffer.getvalue(), compresslevel=9, mtime=0))

    atomic_write(path, write)


def load_checkpoint(path: str | Path, map_location: str | torch.device = "cpu") -> dict[str, Any]:
    """Read a checkpoint safely (``weights_only=True``: no arbitrary code runs)."""
    path = Path(path)
    if not path.is_file():
        raise FileNotFoundError(f"no checkpoint at {path}")
    try:
        with path.open("rb") as f:
            gzipped = f.read(2) == GZIP_MAGIC
        source: Path | io.BytesIO = io.BytesIO(gzip.decompress(path.read_bytes())) if gzipped else path
        state = torch.load(source, map_location=map_location, weights_only=True)
    except Exception as error:  # torch raises several types for corrupt or foreign files
        reason = str(error).splitlines()[0] if str(error) else ""
        raise ValueError(
            f"{path} is not a readable uprightnet checkpoint ({type(error).__name__}: {reason})"
        ) from None
    if not isinstance(state, dict) or state.get("format") != FORMAT or "model" not in state:
        raise ValueError(f"{path} is not an uprightnet checkpoint (format {FORMAT})")
    return state


def dequantize(state: dict[str, torch.Tensor]) -> dict[str, torch.Tensor]:
    """float32 weights from a stored state: float16 as it is, ``KEY.int8`` times ``KEY.scale``
    (one scale per output channel; ``scripts/export_model.py --int8``)."""
    out: dict[str, torch.Tensor] = {}
    for key, value in state.items():
        if key.endswith(".scale") and key[: -len(".scale")] + ".int8" in state:
            continue
        if key.endswith(".int8"):
            base = key[: -len(".int8")]
            scale = state[base + ".scale"].float()
            out[base] = value.float() * scale.view(-1, *([1] * (value.ndim - 1)))
        else:
            out[key] = value.float() if value.is_floating_point() else value
    return out
