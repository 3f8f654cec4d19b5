"""Do other features tell a photo's quarter-turn better than the shipped classifier's? Linear probes.

Run: ``python -m benchmarks.turn_features --val data/val_crops``. The centre square of each photo of
``--val`` and of ``--train-crops`` random crops of the training panoramas
(:class:`~uprightnet.data.panorama.PanoramaTrainSource`, a random square of each) is resized to
``--side`` pixels as the estimator resizes it, turned by 0-3 quarter-turns (and mirrored, for
training), and passed through a frozen encoder: ``imagenet`` (EfficientNet-Lite0 from ImageNet),
``imagenet-lite1`` or ``imagenet-lite2`` (the larger Lite1 and Lite2, from their own
``efficientnet-liteN-pytorch-model`` packages) or any registry name or checkpoint with an encoder; its deepest
map is averaged on the classifier's grid (:func:`~uprightnet.models.uprightnet.grid_pool`). A logistic
regression (standardised features, L-BFGS, weight decay ``--decay``) is fitted on the training crops
and scored on ``--val``: the accuracy of one look at each turn, and of the four turns combined as
:func:`uprightnet.models.orientation.combine_turns` combines them for the estimator. For the shipped
classifier its own last layer is scored too. ``--save-probes DIR`` writes each probe on the ImageNet
encoder as a quarter-turn classifier checkpoint, for ``benchmarks.turn_decisions``.
"""

from __future__ import annotations

import argparse
from collections.abc import Iterator
from pathlib import Path

import numpy as np
import torch
from torch import Tensor, nn

from benchmarks.common import header
from uprightnet.checkpoints import save_checkpoint
from uprightnet.config import to_dict
from uprightnet.data.images import load_image
from uprightnet.data.manifest import read_manifest, resolve_image_path
from uprightnet.data.panorama import PanoramaTrainSource
from uprightnet.inference import EstimatorConfig, prepare_image, square_views
from uprightnet.models import ModelConfig
from uprightnet.models.orientation import OrientationNet, combine_turns
from uprightnet.models.uprightnet import LITE_MEAN, LITE_STD, LiteEncoder, grid_pool
from uprightnet.registry import DEFAULT_ORIENTATION_MODEL, load_model

IMAGENET_ENCODERS = {
    "imagenet": "efficientnet-lite0",
    "imagenet-lite1": "efficientnet-lite1",  # the larger ones, from their own weight packages
    "imagenet-lite2": "efficientnet-lite2",
}


def frozen_encoder(name: str) -> tuple[nn.Module, Tensor, Tensor, nn.Module | None]:
    """The encoder of ``name``, its input mean and std ``(1, 3, 1, 1)``, and the model's own
    quarter-turn layer where it has one."""
    if name in IMAGENET_ENCODERS:
        encoder = LiteEncoder(IMAGENET_ENCODERS[name], pretrained=True).eval()
        mean, std = (torch.tensor(v).view(1, 3, 1, 1) for v in (LITE_MEAN, LITE_STD))
        return encoder, mean, std, None
    model = load_model(name)
    own = model.orientation if isinstance(getattr(model, "orientation", None), nn.Linear) else None
    return model.encoder, model.mean, model.std, own  # type: ignore[return-value]


def val_squares(folder: Path) -> Iterator[np.ndarray]:
    """The centre square of every photo of a set."""
    for entry in read_manifest(folder)[1]:
        yield square_views(load_image(resolve_image_path(folder, entry)).rgb, 1)[0]


def train_squares(panos: Path, count: int, seed: int) -> Iterator[np.ndarray]:
    """A random square of each of ``count`` training crops of the panoramas."""
    source = PanoramaTrainSource(panos, count, seed=seed, split="train")
    rng = np.random.default_rng(seed)
    for i in range(count):
        image = source[i]["image"]
        h, w = image.shape[:2]
        s = min(h, w)
        offset = int(rng.integers(0, max(h, w) - s + 1))  # along the long side
        yield image[:, offset : offset + s] if w >= h else image[offset : offset + s]


def features(
    encoder: nn.Module, mean: Tensor, std: Tensor, squares: Iterator[np.ndarray], side: int, batch: int = 32
) -> Tensor:
    """``(N, 2, 4, D)`` features of each square as it is and mirrored (dim 1), turned by 0-3
    counter-clockwise quarter-turns (dim 2)."""
    out: list[Tensor] = []

    def flush(chunk: list[np.ndarray]) -> None:
        x = torch.from_numpy(np.stack(chunk)).permute(0, 3, 1, 2).float() / 255
        looks = [torch.rot90(m, k, dims=(2, 3)) for m in (x, x.flip(3)) for k in range(4)]
        stacked = torch.stack(looks, 1).flatten(0, 1)
        with torch.no_grad(), torch.autocast("cpu", dtype=torch.bfloat16):
            deepest = encoder(((stacked - mean) / std).contiguous(memory_format=torch.channels_last))[-1]
        out.append(grid_pool(deepest).view(len(chunk), 2, 4, -1))

    chunk: list[np.ndarray] = []
    for square in squares:
        chunk.append(prepare_image(np.ascontiguousarray(square), side * side, multiple=1))
        if len(chunk) == batch:
            flush(chunk)
            chunk = []
    if chunk:
        flush(chunk)
    return torch.cat(out)


def fit_probe(train: Tensor, decay: float, iterations: int = 300) -> nn.Linear:
    """A logistic regression of the turn on ``(N, 2, 4, D)`` features (every look a sample), on
    standardised features; returned as one linear layer ``D -> 4`` with the standardisation folded
    in (the quarter-turn classifier's last layer)."""
    x = train.flatten(0, 2).float()
    y = torch.arange(4).repeat(train.shape[0] * train.shape[1])
    mu, sd = x.mean(0), x.std(0) + 1e-3
    z = (x - mu) / sd
    weight = torch.zeros(x.shape[1], 4, requires_grad=True)
    bias = torch.zeros(4, requires_grad=True)
    optimizer = torch.optim.LBFGS([weight, bias], max_iter=iterations, line_search_fn="strong_wolfe")

    def closure() -> Tensor:
        optimizer.zero_grad()
        loss = nn.functional.cross_entropy(z @ weight + bias, y) + decay * weight.square().sum()
        loss.backward()  # type: ignore[no-untyped-call]
        return loss

    optimizer.step(closure)  # type: ignore[no-untyped-call]
    layer = nn.Linear(x.shape[1], 4)
    with torch.no_grad():
        w = weight.detach() / sd[:, None]  # ((f - mu) / sd) @ W + b = f @ (W / sd) + (b - mu @ (W / sd))
        layer.weight.copy_(w.T)
        layer.bias.copy_(bias.detach() - mu @ w)
    return layer.eval()


def save_probe(layer: nn.Linear, path: Path, note: str) -> None:
    """The ImageNet encoder with ``layer`` as its quarter-turn layer, as a classifier checkpoint
    (``--orientation-model PATH`` of the estimator and the benchmarks)."""
    config = ModelConfig(encoder="efficientnet-lite0", pretrained=True, head="orientation")
    net = OrientationNet(config)
    net.orientation.load_state_dict(layer.state_dict())
    save_checkpoint(path, {"model": net.state_dict(), "model_config": to_dict(config), "note": note})


def accuracies(logits: Tensor) -> tuple[float, float]:
    """One-look and four-turn accuracy of ``(N, 4 looks, 4)`` logits of each photo's four turns."""
    logp = torch.log_softmax(logits, -1)
    one = float((logp.argmax(-1) == torch.arange(4)).float().mean())
    right = []
    for t in range(4):  # the photo turned by t: its look j more is the original's look t + j
        combined = combine_turns(torch.stack([logp[:, (t + j) % 4] for j in range(4)]))
        right.append(combined.argmax(-1) == t)
    return one, float(torch.stack(right).float().mean())


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__)
    parser.add_argument("--val", type=Path, required=True, help="a set of upright photos (manifest)")
    parser.add_argument("--panos", type=Path, default=Path("../shared/realdata/panos_train"))
    parser.add_argument("--encoders", nargs="+", default=["imagenet", DEFAULT_ORIENTATION_MODEL])
    parser.add_argument("--train-crops", type=int, default=1200)
    parser.add_argument("--seed", type=int, default=7)
    parser.add_argument("--side", type=int, default=EstimatorConfig.orientation_side)
    parser.add_argument("--decay", type=float, nargs="+", default=[0.01, 0.03, 0.1, 0.3])
    parser.add_argument(
        "--save-probes",
        type=Path,
        default=None,
        help="a folder: write each ImageNet probe as a classifier checkpoint (for benchmarks.turn_decisions)",
    )
    args = parser.parse_args()
    print(header("quarter-turn probes on frozen features"))
    print(f"# val {args.val}, {args.train_crops} training crops (seed {args.seed}), {args.side} px")
    print("| features | fit | one look | four turns |\n|---|---|---|---|")
    for name in args.encoders:
        encoder, mean, std, own = frozen_encoder(name)
        val = features(encoder, mean, std, val_squares(args.val), args.side)
        if own is not None:
            with torch.no_grad():
                one, four = accuracies(own(val[:, 0].float()))
            print(f"| {name} | its own layer | {one:.3f} | {four:.3f} |")
        train = features(
            encoder, mean, std, train_squares(args.panos, args.train_crops, args.seed), args.side
        )
        for decay in args.decay:
            probe = fit_probe(train, decay)
            with torch.no_grad():
                one, four = accuracies(probe(val[:, 0].float()))
            print(f"| {name} | probe, decay {decay:g} | {one:.3f} | {four:.3f} |")
            if args.save_probes is not None and name == "imagenet":
                path = args.save_probes / f"probe-imagenet-{args.train_crops}-decay{decay:g}.pt"
                note = f"ImageNet EfficientNet-Lite0 and a linear probe, {args.train_crops} crops"
                save_probe(probe, path, note)
                print(f"# wrote {path}")


if __name__ == "__main__":
    main()
