"""Make the figures of ``docs/synthetic.md``.

Run: ``python scripts/synthetic_docs.py [--realdata ../shared/realdata]``. Writes

- ``docs/img/synthetic_contact_sheet.jpg``: 24 random samples (seed 2026), RGB beside normals;
- ``docs/img/synthetic_streets.jpg``: 12 random streets (``scene="streets"``, seed 2026), RGB beside
  normals (black: the sky, off the mask);
- ``docs/img/synthetic_cameras.png``: the camera-parameter distributions (500 drawn cameras), with the
  pitch and roll of the real sets (from their manifests) for comparison;
- ``docs/img/synthetic_vs_real_stats.png``: image statistics of synthetic and real photos;
- ``docs/_build/synthetic_vs_real.jpg``: synthetic samples beside real photos, for looking at here
  (not committed: the real photos may not be copied into the repository).
"""

from __future__ import annotations

import argparse
from dataclasses import replace
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt
import numpy as np
from PIL import Image

from uprightnet.data.manifest import load_arrays, pitch_roll_deg, read_manifest
from uprightnet.data.synthetic.config import SynthConfig
from uprightnet.data.synthetic.render import RayScene
from uprightnet.data.synthetic.rooms import generate_room
from uprightnet.data.synthetic.sample import Sample, render_sample, sample_camera
from uprightnet.data.synthetic.textures import texture_bank

ROOT = Path(__file__).resolve().parents[1]
REAL_SETS = ("sunrgbd", "yud_train", "pano_crops_dev")


def image_stats(img: np.ndarray) -> dict[str, float]:
    x = img.astype(np.float64) / 255
    lum = x @ [0.2126, 0.7152, 0.0722]
    sat = (x.max(-1) - x.min(-1)) / np.maximum(x.max(-1), 1e-6)
    gy, gx = np.gradient(lum)
    return {
        "mean brightness": lum.mean(),
        "RMS contrast": lum.std(),
        "saturation": sat.mean(),
        "mean gradient": np.hypot(gx, gy).mean() * 100,
    }


def tile(img: np.ndarray, w: int, h: int) -> np.ndarray:
    return np.asarray(Image.fromarray(img).resize((w, h), Image.Resampling.BILINEAR))


def contact_sheet(config: SynthConfig, count: int, path: Path) -> list[Sample]:
    """``count`` samples of seed 2026, four pairs (RGB, normals) a row; returns the samples."""
    pairs, samples = [], []
    for i in range(count):
        s = render_sample(config, 2026, i)
        samples.append(s)
        normals = np.where(s.mask[..., None], (s.normals * 0.5 + 0.5) * 255, 0).astype(np.uint8)
        pairs.append(np.concatenate((tile(s.image, 192, 144), tile(normals, 192, 144)), 1))
    rows = [np.concatenate(pairs[i : i + 4], 1) for i in range(0, count, 4)]
    Image.fromarray(np.concatenate(rows, 0)).save(path, quality=82)
    return samples


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--realdata", default=str(ROOT.parent / "shared" / "realdata"))
    args = parser.parse_args()
    config = SynthConfig()
    img_dir = ROOT / "docs" / "img"
    img_dir.mkdir(parents=True, exist_ok=True)

    samples = contact_sheet(config, 24, img_dir / "synthetic_contact_sheet.jpg")
    contact_sheet(replace(config, scene="streets"), 12, img_dir / "synthetic_streets.jpg")

    # camera distributions
    bank = texture_bank()
    cams = []
    for i in range(500):
        streams = np.random.SeedSequence([99, i]).spawn(2)
        scene = generate_room(np.random.default_rng(streams[0]), bank)
        cam, params = sample_camera(
            np.random.default_rng(streams[1]),
            scene.room,
            RayScene(scene.mesh),
            config.camera,
            config.width,
            config.height,
        )
        p, r = pitch_roll_deg(cam.up)
        cams.append((p, r, params["vfov_deg"], params["camera_height_m"]))
    cams_a = np.array(cams)
    real: dict[str, np.ndarray] = {}
    real_dir = Path(args.realdata)
    for name in REAL_SETS:
        if (real_dir / name / "manifest.json").exists():
            _, entries = read_manifest(real_dir / name)
            real[name] = np.array([(e.pitch_deg, e.roll_deg) for e in entries])
    fig, axes = plt.subplots(1, 4, figsize=(16, 3.4))
    for k, (title, lim) in enumerate(
        (
            ("pitch (deg)", (-40, 40)),
            ("roll (deg)", (-25, 25)),
            ("vertical FoV (deg)", (30, 65)),
            ("camera height (m)", (0.5, 2.5)),
        )
    ):
        axes[k].hist(cams_a[:, k], bins=30, range=lim, density=True, alpha=0.6, label="synthetic (500)")
        if k < 2:
            for name, values in real.items():
                axes[k].hist(
                    values[:, k],
                    bins=30,
                    range=lim,
                    density=True,
                    histtype="step",
                    lw=1.5,
                    label=f"{name} ({len(values)})",
                )
        axes[k].set_title(title)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(img_dir / "synthetic_cameras.png", dpi=80)

    # appearance statistics, and the side-by-side sheet kept out of git
    stats = {"synthetic": [image_stats(s.image) for s in samples]}
    real_imgs = []
    for name in REAL_SETS:
        if (real_dir / name / "manifest.json").exists():
            _, entries = read_manifest(real_dir / name)
            imgs = [load_arrays(real_dir / name, e)["image"] for e in entries[:24] if e.indoor is not False]
            stats[name] = [image_stats(tile(im, 256, 192)) for im in imgs]
            real_imgs += imgs[:4]
    keys = list(stats["synthetic"][0])
    fig, axes = plt.subplots(1, len(keys), figsize=(16, 3.2))
    for k, key in enumerate(keys):
        for name, per_image in stats.items():
            axes[k].hist(
                [v[key] for v in per_image], bins=12, density=True, histtype="step", lw=1.5, label=name
            )
        axes[k].set_title(key)
    axes[0].legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(img_dir / "synthetic_vs_real_stats.png", dpi=80)
    if real_imgs:
        build = ROOT / "docs" / "_build"
        build.mkdir(exist_ok=True)
        syn = np.concatenate([tile(s.image, 256, 192) for s in samples[:6]], 1)
        rl = np.concatenate([tile(im, 256, 192) for im in real_imgs[:6]], 1)
        Image.fromarray(np.concatenate((syn, rl), 0)).save(build / "synthetic_vs_real.jpg", quality=85)
    print("mean image statistics:")
    for name, per_image in stats.items():
        print(
            f"  {name:16s} " + "  ".join(f"{key} {np.mean([v[key] for v in per_image]):.3f}" for key in keys)
        )
    print(
        f"cameras: pitch {cams_a[:, 0].min():.1f}..{cams_a[:, 0].max():.1f}, roll {cams_a[:, 1].min():.1f}.."
        f"{cams_a[:, 1].max():.1f}, vfov {cams_a[:, 2].min():.1f}..{cams_a[:, 2].max():.1f}, "
        f"height {cams_a[:, 3].min():.2f}..{cams_a[:, 3].max():.2f}"
    )


if __name__ == "__main__":
    main()
