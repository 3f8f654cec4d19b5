"""Forward time of the network alone at 256x192, by encoder and precision, on this CPU.

Run: ``python -m benchmarks.network [--repeats 20]``. Times one image through the model's maps and
the solver (``model(x)``), ResNet-18 and EfficientNet-Lite0 with the slim decoders (width 16), and the
regression network on EfficientNet-Lite0 without and with its spatial head of 32 channels (the
shipped default), in float32 and in bfloat16
autocast, channels-last (what :class:`uprightnet.Estimator` runs). Target (network issue): at most
40 ms in bf16.
"""

from __future__ import annotations

import argparse

import torch

from benchmarks.common import header, time_call
from uprightnet.models import ModelConfig, build_model


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--repeats", type=int, default=20)
    args = parser.parse_args()
    print(header("network forward, 1 image of 256x192"))
    x = torch.rand(1, 3, 192, 256).contiguous(memory_format=torch.channels_last)
    print("| encoder | head | spatial head | params (M) | fp32 ms | bf16 ms |")
    print("|---|---|---|---|---|---|")
    for encoder, head, spatial in (
        ("resnet18", "uprightnet", 0),
        ("efficientnet-lite0", "uprightnet", 0),
        ("efficientnet-lite0", "regression", 0),
        ("efficientnet-lite0", "regression", 32),
    ):
        config = ModelConfig(
            encoder=encoder,  # type: ignore[arg-type]
            decoder_width=16,
            head=head,  # type: ignore[arg-type]
            pretrained=False,
            spatial_head=spatial,
        )
        model = build_model(config).eval()
        model = model.to(memory_format=torch.channels_last)  # type: ignore[call-overload]
        params = sum(p.numel() for p in model.parameters()) / 1e6
        times = []
        for bf16 in (False, True):

            def run(bf16: bool = bf16, model: torch.nn.Module = model) -> None:
                with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16, enabled=bf16):
                    model(x)

            times.append(1000 * time_call(run, repeats=args.repeats))
        print(f"| {encoder} | {head} | {spatial} | {params:.1f} | {times[0]:.1f} | {times[1]:.1f} |")


if __name__ == "__main__":
    main()
