"""ScanNet as its public release lays out exported frames (``SensReader``'s output).

Layout read::

    ROOT/scene0000_00/color/0.jpg            colour frames (1296x968)
    ROOT/scene0000_00/depth/0.png            uint16 depth in millimetres (640x480)
    ROOT/scene0000_00/pose/0.txt             4x4 camera-to-world matrix (OpenCV camera axes)
    ROOT/scene0000_00/intrinsic/intrinsic_depth.txt   4x4 intrinsics of the depth frames
    ROOT/scene0000_00/normal/0.png           optional: camera-frame normals, (n + 1) / 2 as 8 or 16 bit

The world of a ScanNet scan has z up, so ``up = R_wc^T (0, 0, 1)``. The colour frame is resized to
the depth frame, whose intrinsics then hold; normals come from ``normal/`` where present (the
rendered normals of Zhang and Funkhouser, used by the paper), else from the depth
(:func:`uprightnet.data.depth.normals_from_depth`). Frames whose pose is not finite (ScanNet marks
lost tracking with ``-inf``) are skipped.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

import numpy as np
from PIL import Image

from uprightnet.data.depth import normals_from_depth


def decode_normal_png(path: Path) -> np.ndarray:
    """``(n + 1) / 2`` encoded normals (8- or 16-bit PNG) -> ``(H, W, 3)`` float, 0 where all-zero."""
    raw = np.asarray(Image.open(path))
    scale = 65535.0 if raw.dtype == np.uint16 else 255.0
    n = raw[..., :3].astype(np.float64) / scale * 2 - 1
    norm = np.linalg.norm(n, axis=-1, keepdims=True)
    valid = (raw[..., :3].astype(np.int64).sum(-1) > 0)[..., None] & (norm > 0.5)
    return np.where(valid, n / np.maximum(norm, 1e-12), 0.0).astype(np.float32)


class ScanNetSource:
    """Every exported frame of every scene under ``root`` (or a ``scene*`` folder itself)."""

    def __init__(self, root: str | Path, frame_step: int = 1) -> None:
        root = Path(root)
        scenes = (
            [root]
            if (root / "pose").is_dir()
            else sorted(p for p in root.glob("scene*") if (p / "pose").is_dir())
        )
        if not scenes:
            raise FileNotFoundError(f"no ScanNet scenes (folders with pose/) under {root}")
        self.frames: list[tuple[Path, str]] = []
        for scene in scenes:
            ids = sorted(
                (p.stem for p in (scene / "pose").glob("*.txt")), key=lambda s: int(s) if s.isdigit() else s
            )
            for frame in ids[::frame_step]:
                pose = np.loadtxt(scene / "pose" / f"{frame}.txt")
                if np.isfinite(pose).all():
                    self.frames.append((scene, frame))

    def __len__(self) -> int:
        return len(self.frames)

    def __getitem__(self, index: int) -> dict[str, Any]:
        scene, frame = self.frames[index]
        pose = np.loadtxt(scene / "pose" / f"{frame}.txt").reshape(4, 4)
        K = np.loadtxt(scene / "intrinsic" / "intrinsic_depth.txt").reshape(4, 4)[:3, :3]
        depth = np.asarray(Image.open(scene / "depth" / f"{frame}.png")).astype(np.float64) / 1000.0
        h, w = depth.shape
        with Image.open(scene / "color" / f"{frame}.jpg") as im:
            image = np.asarray(im.convert("RGB").resize((w, h), Image.Resampling.BILINEAR))
        normal_png = scene / "normal" / f"{frame}.png"
        if normal_png.exists():
            normals = decode_normal_png(normal_png)
            mask = np.abs(normals).sum(-1) > 0
        else:
            normals, mask = normals_from_depth(depth, K)
        up = pose[:3, :3].T @ np.array([0.0, 0.0, 1.0])
        return {
            "image": image,
            "normals": normals,
            "mask": mask,
            "K": K,
            "up": up / np.linalg.norm(up),
            "id": f"{scene.name}_{frame}",
        }
