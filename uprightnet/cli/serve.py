"""``uprightnet serve``: a local web page: drop a photo, see its horizon, download it straightened.

``uprightnet serve [--host 127.0.0.1] [--port 7860] [--method hybrid]`` loads the networks once and
serves the page of :mod:`uprightnet.serve` until Ctrl-C; open the address it prints. Offline: the
page loads nothing from the internet. Needs the ``web`` extra (``pip install uprightnet[web]``).
"""

from __future__ import annotations

import argparse
from typing import Any

from uprightnet.cli.common import CliError, verb_parser
from uprightnet.methods import METHODS


def add_parser(sub: Any) -> None:
    p = verb_parser(sub, "serve", "a local web page: drop a photo, download it straightened", __doc__)
    p.add_argument("--host", default="127.0.0.1", help="the address to listen on (default 127.0.0.1)")
    p.add_argument("--port", type=int, default=7860, help="the port (default 7860)")
    p.add_argument("--method", default="hybrid", choices=METHODS, help="the estimation method")
    p.add_argument("--max-upload-mb", type=float, default=40.0, help="the largest upload (default 40 MB)")
    p.set_defaults(run=run)


def run(args: argparse.Namespace) -> int:
    try:
        import uvicorn

        from uprightnet.serve import ServeConfig, create_app
    except ImportError as error:
        raise CliError(
            f"serve needs the web extra ({error.name} is missing): pip install 'uprightnet[web]'"
        ) from None
    if not 0 < args.port < 65536:
        raise CliError(f"--port must be 1-65535, got {args.port}")
    if args.max_upload_mb <= 0:
        raise CliError(f"--max-upload-mb must be positive, got {args.max_upload_mb:g}")
    app = create_app(ServeConfig(method=args.method, max_upload_mb=args.max_upload_mb))
    print(f"uprightnet serve: open http://{args.host}:{args.port}/ (Ctrl-C stops)", flush=True)
    try:
        uvicorn.run(app, host=args.host, port=args.port, log_level="warning")
    except OSError as error:  # the port is taken, or the address is not this machine's
        raise CliError(f"cannot listen on {args.host}:{args.port}: {error.strerror or error}") from None
    return 0
