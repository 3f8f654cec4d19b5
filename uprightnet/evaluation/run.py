"""Predict up vectors on a set in the manifest format, write them, and score them.

``predict_set`` writes ``predictions.csv`` (``id, pitch_deg, roll_deg, up_x, up_y, up_z``);
``score_predictions`` reads it back with the set's manifest, so a new metric needs no new inference.
"""

from __future__ import annotations

import csv
import logging
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np
import torch
from PIL import Image

from uprightnet.data.manifest import Entry, pitch_roll_deg, read_manifest
from uprightnet.evaluation.metrics import errors_deg, summarize

log = logging.getLogger(__name__)

COLUMNS = ("id", "pitch_deg", "roll_deg", "up_x", "up_y", "up_z")


def prepare_image(image: np.ndarray, area: int = 256 * 192, multiple: int = 32) -> np.ndarray:
    """Resize isotropically and centre-crop to about ``area`` pixels with sides multiples of ``multiple``.

    The output size is the multiple-of-32 size nearest to the image scaled to ``area``; the image is
    scaled to cover it and the overhang cropped. Neither step rotates the camera, so the up vector of
    the result is the original's.
    """
    h, w = image.shape[:2]
    s = math.sqrt(area / (w * h))
    cw = max(multiple, round(w * s / multiple) * multiple)
    ch = max(multiple, round(h * s / multiple) * multiple)
    cover = max(cw / w, ch / h)
    nw, nh = max(cw, round(w * cover)), max(ch, round(h * cover))
    resized = np.asarray(Image.fromarray(image).resize((nw, nh), Image.Resampling.BILINEAR))
    x0, y0 = (nw - cw) // 2, (nh - ch) // 2
    return resized[y0 : y0 + ch, x0 : x0 + cw]


@dataclass
class PredictReport:
    predicted: int = 0
    failed: dict[str, str] = field(default_factory=dict)


@torch.no_grad()
def predict_set(
    model: torch.nn.Module,
    folder: str | Path,
    out_csv: str | Path,
    device: str | torch.device = "cpu",
    area: int = 256 * 192,
    progress: Any = None,
) -> PredictReport:
    """Run ``model`` on every image of the set; a bad image is reported and skipped."""
    folder = Path(folder)
    _, entries = read_manifest(folder)
    report = PredictReport()
    rows = []
    items = progress(entries) if progress else entries
    bf16 = torch.device(device).type == "cpu"
    for entry in items:
        try:
            with Image.open(folder / entry.image) as im:
                image = np.asarray(im.convert("RGB"))
        except (OSError, ValueError) as error:
            report.failed[entry.id] = f"cannot read {entry.image}: {error}"
            log.error("%s: %s", entry.id, report.failed[entry.id])
            continue
        x = (
            torch.from_numpy(prepare_image(image, area).copy())
            .permute(2, 0, 1)[None]
            .float()
            .div(255)
            .to(device)
        )
        with torch.autocast(torch.device(device).type, dtype=torch.bfloat16, enabled=bf16):
            up = model(x).up[0].double().cpu().numpy()
        pitch, roll = pitch_roll_deg(up)
        rows.append((entry.id, f"{pitch:.6f}", f"{roll:.6f}", *(f"{v:.8f}" for v in up)))
        report.predicted += 1
    out_csv = Path(out_csv)
    out_csv.parent.mkdir(parents=True, exist_ok=True)
    with out_csv.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(COLUMNS)
        w.writerows(rows)
    return report


def read_predictions(path: str | Path) -> dict[str, np.ndarray]:
    """``predictions.csv`` -> ``{id: up (3,)}``."""
    with Path(path).open() as f:
        reader = csv.DictReader(f)
        missing = set(COLUMNS) - set(reader.fieldnames or [])
        if missing:
            raise ValueError(f"{path} lacks the columns {sorted(missing)}")
        return {r["id"]: np.array([float(r["up_x"]), float(r["up_y"]), float(r["up_z"])]) for r in reader}


def matched_errors(
    predictions: str | Path, folder: str | Path
) -> tuple[list[Entry], int, dict[str, np.ndarray]]:
    """The set's entries that have a saved prediction, the set's size, and their errors (degrees)."""
    preds = read_predictions(predictions)
    _, entries = read_manifest(folder)
    scored = [e for e in entries if e.id in preds]
    if not scored:
        return scored, len(entries), {k: np.zeros(0) for k in ("angle", "pitch", "roll")}
    errors = errors_deg(np.stack([preds[e.id] for e in scored]), np.stack([e.up for e in scored]))
    return scored, len(entries), errors


def score_errors(name: str, scored: list[Entry], total: int, errors: dict[str, np.ndarray]) -> dict[str, Any]:
    """Metrics of all images, and of indoor / outdoor apart where the manifest says which."""
    indoor = np.array([e.indoor for e in scored], dtype=object)
    groups = {"all": np.ones(len(scored), dtype=bool)}
    if any(e.indoor is not None for e in scored) and len({e.indoor for e in scored}) > 1:
        groups["indoor"] = indoor == True  # noqa: E712 (an object array: None stays out)
        groups["outdoor"] = indoor == False  # noqa: E712
    out: dict[str, Any] = {"set": name, "missing": total - len(scored)}
    for group, keep in groups.items():
        if keep.any():
            out[group] = summarize({k: v[keep] for k, v in errors.items()})
    return out


def score_predictions(predictions: str | Path, folder: str | Path) -> dict[str, Any]:
    """Metrics of saved predictions against a set's manifest (see :func:`score_errors`)."""
    return score_errors(Path(folder).name, *matched_errors(predictions, folder))


def error_table(metrics: dict[str, Any]) -> str:
    """The paper's table layout: angular, pitch and roll errors (mean and median, degrees), then AUC."""
    lines = [
        "| set | n | angle mean | angle median | pitch mean | pitch median | roll mean | roll median "
        "| AUC@1 | AUC@5 | AUC@10 |",
        "|---|---|---|---|---|---|---|---|---|---|---|",
    ]
    for group in ("all", "indoor", "outdoor"):
        if group not in metrics:
            continue
        m = metrics[group]
        name = metrics["set"] if group == "all" else f"{metrics['set']} ({group})"
        lines.append(
            f"| {name} | {m['count']} | {m['angle_mean_deg']:.2f} | {m['angle_median_deg']:.2f} | "
            f"{m['pitch_mean_deg']:.2f} | {m['pitch_median_deg']:.2f} | {m['roll_mean_deg']:.2f} | "
            f"{m['roll_median_deg']:.2f} | {m['auc@1']:.3f} | {m['auc@5']:.3f} | {m['auc@10']:.3f} |"
        )
    return "\n".join(lines)


def plot_cdf(errors: dict[str, np.ndarray], title: str, out_png: str | Path, max_deg: float = 20.0) -> bool:
    """Error CDFs (angle, pitch, roll; degrees); False when matplotlib is not installed."""
    try:
        import matplotlib

        matplotlib.use("Agg")
        import matplotlib.pyplot as plt
    except ImportError:
        log.warning("matplotlib is not installed: no CDF plot")
        return False
    fig, ax = plt.subplots(figsize=(5, 3.5))
    for key, values in errors.items():
        x = np.sort(values)
        ax.plot(np.r_[0, x], np.r_[0, np.arange(1, len(x) + 1) / len(x)], label=key)
    ax.set_xlim(0, max_deg)
    ax.set_ylim(0, 1)
    ax.set_xlabel("error (degrees)")
    ax.set_ylabel("fraction of images")
    ax.set_title(title)
    ax.legend()
    ax.grid(alpha=0.3)
    fig.tight_layout()
    fig.savefig(out_png, dpi=90)
    plt.close(fig)
    return True
