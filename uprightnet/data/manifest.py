"""The on-disk dataset format shared by the real sets in ``shared/realdata`` and our synthetic sets.

A set is a folder with ``manifest.json``::

    {"name", "source", "license", "convention", "count",
     "entries": [{"id", "image", "width", "height", "K", "up", "pitch_deg", "roll_deg", "indoor",
                  "normals"?, "depth"?, "params"?}]}

``image``, ``normals`` and ``depth`` are paths relative to the folder. ``normals`` (synthetic sets)
is a ``.npy`` of float16 ``(H, W, 3)`` camera-frame unit normals, all zero where no surface was hit
or the mask is off; ``depth`` an optional ``.npy`` of float16 metres.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from uprightnet.io import atomic_write

CONVENTION = (
    "camera: x right, y down, z forward (OpenCV). up: unit world-up direction in camera coordinates "
    "(level camera: (0,-1,0)). pitch = asin(up_z) (> 0: camera looks up); roll = atan2(up_x, -up_y) "
    "(> 0: horizon descends to the right). K: pixel coordinates with the centre of the top-left pixel "
    "at (0,0)."
)


class ManifestError(ValueError):
    """A manifest that is missing, unreadable or not in the expected schema."""


@dataclass(frozen=True)
class Entry:
    id: str
    image: str
    width: int
    height: int
    K: np.ndarray  # (3, 3)
    up: np.ndarray  # (3,)
    pitch_deg: float
    roll_deg: float
    indoor: bool | None = None
    normals: str | None = None
    depth: str | None = None
    params: dict[str, Any] = field(default_factory=dict)

    @staticmethod
    def from_json(d: dict[str, Any]) -> Entry:
        try:
            return Entry(
                id=str(d["id"]),
                image=str(d["image"]),
                width=int(d["width"]),
                height=int(d["height"]),
                K=np.asarray(d["K"], dtype=np.float64).reshape(3, 3),
                up=np.asarray(d["up"], dtype=np.float64).reshape(3),
                pitch_deg=float(d["pitch_deg"]),
                roll_deg=float(d["roll_deg"]),
                indoor=d.get("indoor"),
                normals=d.get("normals"),
                depth=d.get("depth"),
                params=dict(d.get("params", {})),
            )
        except (KeyError, TypeError, ValueError, AttributeError) as error:
            name = d.get("id", "?") if isinstance(d, dict) else "?"
            raise ManifestError(f"bad manifest entry {name!r}: {error}") from None

    def __post_init__(self) -> None:
        where = f"bad manifest entry {self.id!r}"
        if not self.id:
            raise ManifestError(f"{where}: empty id")
        if self.width < 1 or self.height < 1:
            raise ManifestError(f"{where}: width and height must be positive, got {self.width}x{self.height}")
        if not np.isfinite(self.K).all() or self.K[0, 0] <= 0 or self.K[1, 1] <= 0:
            raise ManifestError(f"{where}: K must be finite with positive focal lengths")
        norm = float(np.linalg.norm(self.up)) if np.isfinite(self.up).all() else float("nan")
        if not (abs(norm - 1) < 1e-3):
            raise ManifestError(f"{where}: up must be a finite unit vector, got {self.up.tolist()}")
        if self.indoor is not None and not isinstance(self.indoor, bool):
            raise ManifestError(f"{where}: indoor must be true, false or absent")

    def to_json(self) -> dict[str, Any]:
        d: dict[str, Any] = {
            "id": self.id,
            "image": self.image,
            "width": self.width,
            "height": self.height,
            "K": [[round(float(v), 6) for v in row] for row in self.K],
            "up": [round(float(v), 8) for v in self.up],
            "pitch_deg": round(self.pitch_deg, 6),
            "roll_deg": round(self.roll_deg, 6),
        }
        for key in ("indoor", "normals", "depth"):
            if getattr(self, key) is not None:
                d[key] = getattr(self, key)
        if self.params:
            d["params"] = self.params
        return d


def pitch_roll_deg(up: np.ndarray) -> tuple[float, float]:
    """The convention's pitch and roll (degrees) of an up vector ``(3,)``."""
    import torch

    from uprightnet.geometry import pitch_roll_from_up

    pitch, roll = pitch_roll_from_up(torch.as_tensor(np.asarray(up, dtype=np.float64)))
    return math.degrees(float(pitch)), math.degrees(float(roll))


def read_manifest_raw(folder: str | Path) -> dict[str, Any]:
    """The parsed ``manifest.json`` of a folder (any schema with an ``entries`` list)."""
    path = Path(folder) / "manifest.json"
    if not Path(folder).is_dir():
        what = "is a file, not a dataset folder" if Path(folder).exists() else "does not exist"
        raise ManifestError(f"the dataset folder {folder} {what}")
    try:
        data = json.loads(path.read_text())
    except FileNotFoundError:
        raise ManifestError(f"no manifest.json in {folder}") from None
    except json.JSONDecodeError as error:
        raise ManifestError(f"{path} is not valid JSON: {error}") from None
    if not isinstance(data, dict) or not isinstance(data.get("entries"), list):
        raise ManifestError(f"{path} has no 'entries' list")
    return data


def read_manifest(folder: str | Path) -> tuple[dict[str, Any], list[Entry]]:
    """The header (everything but ``entries``) and the entries of a set."""
    data = read_manifest_raw(folder)
    header = {k: v for k, v in data.items() if k != "entries"}
    entries = [Entry.from_json(e) for e in data["entries"]]
    seen: set[str] = set()
    for e in entries:
        if e.id in seen:
            raise ManifestError(f"{Path(folder) / 'manifest.json'}: duplicate id {e.id!r}")
        seen.add(e.id)
    return header, entries


def resolve_image_path(folder: str | Path, entry: Entry, key: str = "image") -> Path:
    """The path of an entry's file inside the set folder; a path that leaves the folder is an error."""
    root = Path(folder).resolve()
    rel = getattr(entry, key)
    path = (root / rel).resolve()
    if not path.is_relative_to(root):
        raise ManifestError(f"entry {entry.id!r}: {key} path {rel!r} leaves the set folder")
    return path


def write_json_atomic(path: str | Path, data: Any) -> None:
    """Write JSON to ``path`` by writing a temporary file beside it and renaming it."""
    text = json.dumps(data, indent=1)
    atomic_write(path, lambda tmp: tmp.write_text(text))


def write_manifest(folder: str | Path, header: dict[str, Any], entries: list[Entry]) -> None:
    write_json_atomic(
        Path(folder) / "manifest.json",
        {**header, "count": len(entries), "entries": [e.to_json() for e in entries]},
    )


def load_arrays(folder: str | Path, entry: Entry) -> dict[str, np.ndarray]:
    """The entry's image ``(H, W, 3)`` uint8 RGB, and its normals / mask / depth where present."""
    from PIL import Image

    folder = Path(folder)
    with Image.open(resolve_image_path(folder, entry)) as im:
        out = {"image": np.asarray(im.convert("RGB"))}
    if entry.normals is not None:
        normals = np.load(resolve_image_path(folder, entry, "normals")).astype(np.float32)
        out["normals"] = normals
        out["mask"] = np.abs(normals).sum(-1) > 0
    if entry.depth is not None:
        out["depth"] = np.load(resolve_image_path(folder, entry, "depth")).astype(np.float32)
    return out
