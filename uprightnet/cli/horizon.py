"""``uprightnet horizon``: the up vector, horizon line and vertical vanishing point of a camera.

Example: ``uprightnet horizon --pitch 10 --roll 5 --focal 500 --size 640x480``.
"""

from __future__ import annotations

import argparse
import json
import math
from typing import Any

from uprightnet.cli.common import CliError, verb_parser


def add_parser(sub: Any) -> None:
    p = verb_parser(
        sub, "horizon", "up vector, horizon and vertical vanishing point from pitch and roll", __doc__
    )
    p.add_argument("--pitch", type=float, required=True, help="degrees, > 0 looks up")
    p.add_argument("--roll", type=float, required=True, help="degrees, > 0 horizon descends right")
    p.add_argument("--focal", type=float, required=True, help="focal length in pixels")
    p.add_argument("--size", required=True, help="image size WxH in pixels, e.g. 640x480")
    p.add_argument("--json", action="store_true", help="print JSON instead of text")
    p.set_defaults(run=run)


def parse_size(text: str) -> tuple[int, int]:
    """``"640x480" -> (640, 480)``; raises :class:`CliError` on anything else."""
    parts = text.lower().split("x")
    try:
        width, height = (int(v) for v in parts)
    except ValueError:
        raise CliError(f"size must look like WIDTHxHEIGHT (e.g. 640x480), got {text!r}") from None
    if width <= 0 or height <= 0:
        raise CliError(f"size must be positive, got {text!r}")
    return width, height


def run(args: argparse.Namespace) -> int:
    import torch

    from uprightnet.geometry import (
        centred_intrinsics,
        horizon_line,
        up_from_pitch_roll,
        vertical_vanishing_point,
    )

    width, height = parse_size(args.size)
    if not args.focal > 0:
        raise CliError(f"focal must be positive, got {args.focal}")
    if not -90 <= args.pitch <= 90:
        raise CliError(f"pitch must be within [-90, 90] degrees, got {args.pitch}")
    K = centred_intrinsics(float(args.focal), width, height)
    pitch = torch.tensor(math.radians(args.pitch), dtype=torch.float64)
    up = up_from_pitch_roll(pitch, torch.tensor(math.radians(args.roll), dtype=torch.float64))
    line = horizon_line(K, up)
    vvp = vertical_vanishing_point(K, up)
    result: dict[str, Any] = {"up": [round(v, 6) + 0.0 for v in up.tolist()]}  # + 0.0: no "-0.0"
    a, b, c = line.tolist()
    if math.hypot(a, b) * 1e6 < abs(c) / max(width, height):  # the camera looks straight up or down
        result["horizon_line"] = None
        result["horizon"] = "at infinity (the camera looks straight up or down)"
    else:
        result["horizon_line"] = [round(v, 6) for v in line.tolist()]
        if abs(b) > 1e-9:  # the rows where the horizon meets the left and right edges
            result["horizon_left_y"] = round(-c / b, 3)
            result["horizon_right_y"] = round(-(a * (width - 1) + c) / b, 3)
    vx, vy, vz = vvp.tolist()
    if abs(vz) > 1e-9 * math.hypot(vx, vy):
        result["vertical_vanishing_point"] = [round(vx / vz, 3), round(vy / vz, 3)]
    else:
        norm = math.hypot(vx, vy)
        result["vertical_vanishing_point"] = None
        result["vertical_vanishing_direction"] = [round(vx / norm, 6), round(vy / norm, 6)]
    if args.json:
        print(json.dumps(result))
    else:
        for key, value in result.items():
            print(f"{key}: {value}")
    return 0
