"""``uprightnet export --onnx OUT.onnx``: the network as ONNX (the solver stays outside).

The graph maps ``image`` ``(B, 3, H, W)`` RGB in [0, 1] to the up vector ``up`` ``(B, 3)`` for
the default network (a pitch and roll regression), or for an UprightNet (``--checkpoint
real-lite0-turns``) to the per-pixel ``frames``, ``layout`` and ``weights``; solve for its up
vector with ``uprightnet.models.solve_from_maps``. Needs the ``onnx`` package (``pip install
onnx``); run it with ``onnxruntime``.
"""

from __future__ import annotations

import argparse
from pathlib import Path
from typing import Any

from uprightnet.cli.common import CliError, verb_parser


def add_parser(sub: Any) -> None:
    p = verb_parser(sub, "export", "export the network to ONNX", __doc__)
    p.add_argument("--onnx", required=True, metavar="OUT", help="the .onnx file to write")
    p.add_argument("--checkpoint", default=None, help="checkpoint file or model name (default: shipped)")
    p.add_argument("--size", default="256x192", help="WxH of the tracing input (default 256x192)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    from uprightnet.cli.horizon import parse_size
    from uprightnet.export import export_onnx
    from uprightnet.registry import load_model

    size = parse_size(args.size)
    out = Path(args.onnx)
    if not out.parent.is_dir():
        raise CliError(f"the folder of {out} does not exist")
    try:
        import onnx  # noqa: F401
    except ImportError:
        raise CliError("ONNX export needs the onnx package: pip install onnx") from None
    try:
        model = load_model(args.checkpoint)
    except (FileNotFoundError, ValueError, RuntimeError) as error:
        raise CliError(str(error).splitlines()[0]) from None
    try:
        export_onnx(model, out, size)
    except ValueError as error:
        raise CliError(str(error)) from None
    except OSError as error:
        raise CliError(f"cannot write {out}: {error.strerror or error}") from None
    outputs = "frames, layout, weights" if hasattr(model, "maps") else "up (B, 3)"
    print(f"wrote {out} ({out.stat().st_size / 2**20:.1f} MiB): image (B, 3, H, W) -> {outputs}")
    return 0
