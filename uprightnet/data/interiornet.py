"""InteriorNet as its public release lays out a scene (the HD7 sequences).

Layout read::

    ROOT/<scene>/original_1_1/cam0/data/<timestamp>.png     RGB frames (640x480)
    ROOT/<scene>/original_1_1/depth0/data/<timestamp>.png   uint16 depth in millimetres
    ROOT/<scene>/original_1_1/normal0/data/<timestamp>.png  optional normals, (n + 1) / 2, camera frame
    ROOT/<scene>/velocity_angular_1_1/cam0.render           poses, one line per frame:
        timestamp  position(x, y, z)  look-at(x, y, z)  up(x, y, z)    (world frame, z up)
    ROOT/<scene>/velocity_angular_1_1/cam0.ccam             optional intrinsics, one line per frame:
        f cx cy k1 k2 k3  qw qx qy qz  px py pz  width height

Lines starting with ``#`` are comments. The camera looks from ``position`` towards ``look-at``; the
camera's own up direction is ``up``, so its y axis (down) is ``-up`` made orthogonal to the view.
Without ``cam0.ccam`` the release's fixed intrinsics ``f = 600, c = (320, 240)`` are used. The
world up is ``(0, 0, 1)``; ground truth normals come from ``normal0`` where present (taken as
OpenCV camera axes), else from the depth. Our reading of the layout is tested on fabricated samples;
check a few real frames (``uprightnet.data.interiornet.InteriorNetSource(root)[0]``) before training.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from uprightnet.data.depth import normals_from_depth
from uprightnet.data.scannet import decode_normal_png

DEFAULT_K = np.array([[600.0, 0, 320.0], [0, 600.0, 240.0], [0, 0, 1]])


def rotation_from_look_at(position: np.ndarray, look_at: np.ndarray, up: np.ndarray) -> np.ndarray:
    """``R_wc`` (camera -> world, OpenCV camera axes) of a camera at ``position`` looking at
    ``look_at`` with its up direction ``up``."""
    z = look_at - position
    z = z / np.linalg.norm(z)
    y = -(up - (up @ z) * z)
    y = y / np.linalg.norm(y)
    x = np.cross(y, z)
    return np.stack((x, y, z), 1)


def _rows(path: Path) -> list[list[float]]:
    rows = []
    for line in path.read_text().splitlines():
        line = line.strip()
        if line and not line.startswith("#"):
            rows.append([float(v) for v in line.replace(",", " ").split()])
    return rows


class InteriorNetSource:
    """Every frame of every scene under ``root`` (or one scene folder itself)."""

    def __init__(self, root: str | Path, trajectory: str = "1_1") -> None:
        root = Path(root)
        marker = f"velocity_angular_{trajectory}"
        scenes = (
            [root] if (root / marker).is_dir() else sorted(p for p in root.iterdir() if (p / marker).is_dir())
        )
        if not scenes:
            raise FileNotFoundError(f"no InteriorNet scenes (folders with {marker}/) under {root}")
        self.frames: list[dict[str, Any]] = []
        for scene in scenes:
            renders = _rows(scene / marker / "cam0.render")
            ccam_path = scene / marker / "cam0.ccam"
            ccam = _rows(ccam_path) if ccam_path.exists() else []
            data = scene / f"original_{trajectory}"
            for i, row in enumerate(renders):
                stamp = f"{int(row[0]):019d}"
                K = DEFAULT_K
                if i < len(ccam):
                    f, cx, cy = ccam[i][:3]
                    K = np.array([[f, 0, cx], [0, f, cy], [0, 0, 1.0]])
                R = rotation_from_look_at(np.array(row[1:4]), np.array(row[4:7]), np.array(row[7:10]))
                self.frames.append({"scene": scene, "data": data, "stamp": stamp, "K": K, "R_wc": R})

    def __len__(self) -> int:
        return len(self.frames)

    def __getitem__(self, index: int) -> dict[str, Any]:
        fr = self.frames[index]
        data, stamp = fr["data"], fr["stamp"]
        with Image.open(data / "cam0" / "data" / f"{stamp}.png") as im:
            image = np.asarray(im.convert("RGB"))
        normal_png = data / "normal0" / "data" / f"{stamp}.png"
        if normal_png.exists():
            normals = decode_normal_png(normal_png)
            mask = np.abs(normals).sum(-1) > 0
        else:
            depth = (
                np.asarray(Image.open(data / "depth0" / "data" / f"{stamp}.png")).astype(np.float64) / 1000.0
            )
            normals, mask = normals_from_depth(depth, fr["K"])
        up = fr["R_wc"].T @ np.array([0.0, 0.0, 1.0])
        return {
            "image": image,
            "normals": normals,
            "mask": mask,
            "K": fr["K"],
            "up": up,
            "id": f"{fr['scene'].name}_{stamp}",
        }
