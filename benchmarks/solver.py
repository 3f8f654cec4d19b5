"""Cost of the up-vector solver against one pass that merely reads its inputs.

Run: ``python -m benchmarks.solver [--batch 8] [--size 384x288] [--backward]``. Prints the median
time of ``solve_up`` (forming ``H`` and ``g`` and solving) and of summing the same inputs, and their
ratio (the foundation issue asks for at most 10 on the CPU), for the two memory layouts a caller
can hand it: frames viewed from the network's channel-first maps (``frame_map_to_frames``, what the
model does; no copy) and contiguous ``(B, N, 3, 3)`` tensors (one transposing copy first).
"""

from __future__ import annotations

import argparse

import torch

from benchmarks.common import header, time_call
from uprightnet import solve_up
from uprightnet.geometry import frame_map_to_frames


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--batch", type=int, default=8)
    parser.add_argument("--size", default="384x288", help="W x H pixels")
    parser.add_argument("--repeats", type=int, default=20)
    parser.add_argument("--backward", action="store_true", help="also time forward + backward")
    parser.add_argument("--device", default="cpu")
    args = parser.parse_args()
    w, h = (int(v) for v in args.size.lower().split("x"))
    n = w * h
    gen = torch.Generator().manual_seed(0)
    maps = torch.randn(args.batch, 9, h, w, generator=gen).to(args.device)
    layout_map = torch.randn(args.batch, 3, h, w, generator=gen).to(args.device)
    weight_map = torch.rand(args.batch, 3, h, w, generator=gen).to(args.device)
    as_maps = (
        frame_map_to_frames(maps).reshape(args.batch, n, 3, 3),
        layout_map.reshape(args.batch, 3, n).transpose(1, 2),
        weight_map.reshape(args.batch, 3, n).transpose(1, 2),
    )
    contiguous = tuple(t.contiguous() for t in as_maps)

    def sync() -> None:
        if maps.device.type == "cuda":
            torch.cuda.synchronize()

    print(header("solver vs reading the inputs"))
    print(f"batch {args.batch} x {w}x{h} pixels ({n} per image), float32, {args.device}")
    for name, inputs in (("channel-first maps", as_maps), ("contiguous (B,N,3,3)", contiguous)):

        def read(inputs: tuple[torch.Tensor, ...] = inputs) -> None:
            sum(t.sum() for t in inputs)
            sync()

        def solve(inputs: tuple[torch.Tensor, ...] = inputs) -> None:
            with torch.no_grad():
                solve_up(inputs[0], inputs[1], inputs[2])
            sync()

        t_read = time_call(read, args.repeats)
        t_solve = time_call(solve, args.repeats)
        print(f"[{name}]")
        print(f"  read (sum of inputs):  {t_read * 1e3:8.2f} ms")
        print(f"  solve_up forward:      {t_solve * 1e3:8.2f} ms")
        print(f"  ratio solve / read:    {t_solve / t_read:8.2f}")
        if args.backward:
            params = [t.detach().clone().requires_grad_() for t in inputs]

            def solve_backward(params: list[torch.Tensor] = params) -> None:
                solve_up(params[0], params[1], params[2]).sum().backward()
                sync()

            t_back = time_call(solve_backward, args.repeats)
            print(f"  solve_up fwd + bwd:    {t_back * 1e3:8.2f} ms")
            print(f"  ratio fwd+bwd / read:  {t_back / t_read:8.2f}")


if __name__ == "__main__":
    main()
