"""Make the README's picture: the example photo, its estimate drawn on it, its straightened copy.

Run: ``python scripts/readme_figure.py``. Writes ``docs/img/readme_example.jpg`` (three panels of
the shipped example room, a render of our own generator, each 320 px wide).
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from PIL import Image

import uprightnet
from uprightnet.straighten import straighten
from uprightnet.visualize import overlay

OUT = Path(__file__).resolve().parents[1] / "docs" / "img" / "readme_example.jpg"


def main() -> None:
    path = uprightnet.example_path()
    est = uprightnet.Estimator().estimate(path, return_maps=True)
    photo = np.asarray(Image.open(path).convert("RGB"))
    level = straighten(photo, est.K, est.up).image
    panels = [Image.fromarray(photo), overlay(photo, est), Image.fromarray(level)]
    width = 320
    panels = [p.resize((width, round(p.height * width / p.width)), Image.Resampling.LANCZOS) for p in panels]
    height = max(p.height for p in panels)
    sheet = Image.new("RGB", (width * 3 + 8, height), (255, 255, 255))
    for i, panel in enumerate(panels):
        sheet.paste(panel, (i * (width + 4), (height - panel.height) // 2))
    OUT.parent.mkdir(parents=True, exist_ok=True)
    sheet.save(OUT, quality=85)
    print(f"{OUT}: {OUT.stat().st_size // 1024} KiB; pitch {est.pitch_deg:+.2f}, roll {est.roll_deg:+.2f}")


if __name__ == "__main__":
    main()
