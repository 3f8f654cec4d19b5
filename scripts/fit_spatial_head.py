"""New heads of a regression network fitted on its frozen encoder: stage one of a spatial head
(``model.spatial_head``), or the uncertainty head (``model.uncertainty``) alone.

Run: ``python scripts/fit_spatial_head.py configs/cpu-real-reg-spatial.yaml --source real-lite0-reg``
(writes the config's ``init``, where ``uprightnet train`` then starts the whole network from), or
``python scripts/fit_spatial_head.py configs/cpu-real-reg-uncertainty.yaml --source real-lite0-reg
--only log_scale`` (only the layers whose names contain ``log_scale`` learn: the angles stay the
source's to the last bit, and the head learns the Laplace scale of their errors).

The source network's weights go into the config's model (the spatial head starting at zero, see
``Trainer.init_from``); its encoder stays as it is. The deepest features of ``--data-epochs``
epochs of the config's training view (crops, mirrors and jitter drawn as training draws them) are
computed once, in the config's precision, and the heads (the pooled one and the spatial one) are
fitted on them with the baseline's own loss (AdamW, a one-cycle rate): minutes instead of the hours
a zero head would take to grow at the rate that fine-tunes the encoder. Prints the validation error
before and after. Features take ``C x 48 x 2`` bytes each (2.3 GB for two epochs of 9472).
"""

from __future__ import annotations

import argparse
import math
import time

import torch

from uprightnet.checkpoints import save_checkpoint
from uprightnet.cli.train import load_train_config
from uprightnet.config import to_dict
from uprightnet.models.baselines import BaselineNet, baseline_losses
from uprightnet.training.loop import Trainer


def cached_features(trainer: Trainer, epochs: int, batch_size: int = 32) -> tuple[torch.Tensor, ...]:
    """``(features (N, C, h, w) float16, up (N, 3), K (N, 3, 3))`` of ``epochs`` epochs of the
    training view, through the frozen encoder."""
    model = trainer.model
    assert isinstance(model, BaselineNet)
    model.eval()
    feats, ups, Ks = [], [], []
    for epoch in range(epochs):
        trainer.train_set.set_epoch(epoch)
        loader = torch.utils.data.DataLoader(
            trainer.train_set, batch_size=batch_size, num_workers=trainer.config.data.workers
        )
        start = time.perf_counter()
        for i, batch in enumerate(loader):
            batch = trainer.to_device(batch)
            with torch.no_grad(), trainer.autocast():
                feats.append(model.features(batch["image"]).half().cpu())
            ups.append(batch["up"].float().cpu())
            Ks.append(batch["K"].float().cpu())
            if i % 50 == 0:
                seconds = time.perf_counter() - start
                print(f"features: epoch {epoch}, batch {i} of {len(loader)}, {seconds:.0f} s")
    return torch.cat(feats), torch.cat(ups), torch.cat(Ks)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("config", help="the training config whose model has a spatial head")
    parser.add_argument("--source", required=True, help="checkpoint or model name to start from")
    parser.add_argument("--out", help="where to write (default: the config's init)")
    parser.add_argument("--data-epochs", type=int, default=2)
    parser.add_argument("--epochs", type=int, default=12, help="passes of the heads over the features")
    parser.add_argument("--lr", type=float, default=1e-3)
    parser.add_argument("--weight-decay", type=float, default=1e-4)
    parser.add_argument("--batch-size", type=int, default=64)
    parser.add_argument("--only", default=None, help="fit only the parameters whose names contain this")
    parser.add_argument("overrides", nargs="*", help="key.sub=value, as for uprightnet train")
    args = parser.parse_intermixed_args()
    config = load_train_config(args.config, args.overrides)
    out = args.out or config.init
    if not (config.model.spatial_head or config.model.uncertainty) or out is None:
        parser.error(
            "the config needs model.spatial_head > 0 or model.uncertainty, and an init (or --out) to write"
        )
    torch.manual_seed(config.seed)
    trainer = Trainer(config)
    trainer.init_from(args.source)
    model = trainer.model
    assert isinstance(model, BaselineNet)
    print("validation before:", trainer.evaluate())
    feats, ups, Ks = cached_features(trainer, args.data_epochs)
    size = (config.data.width, config.data.height)
    heads = [
        p
        for n, p in model.named_parameters()
        if not n.startswith("encoder.") and (args.only is None or args.only in n)
    ]
    if not heads:
        parser.error(f"no parameter of the network's heads has {args.only!r} in its name")
    for p in model.parameters():
        p.requires_grad_(any(p is h for h in heads))
    optimizer = torch.optim.AdamW(heads, lr=args.lr, weight_decay=args.weight_decay)
    per_epoch = len(feats) // args.batch_size
    schedule = torch.optim.lr_scheduler.OneCycleLR(
        optimizer, args.lr, total_steps=args.epochs * per_epoch, pct_start=0.1
    )
    for epoch in range(args.epochs):
        model.train(args.only is None)  # fitting part of a head: the rest answers as it does deployed
        model.encoder.eval()  # its batch norm statistics stay the source's
        order, total = torch.randperm(len(feats)), 0.0
        for i in range(per_epoch):
            idx = order[i * args.batch_size : (i + 1) * args.batch_size]
            pred = model.from_features(feats[idx].to(trainer.device), size)
            terms = baseline_losses(pred, ups[idx].to(trainer.device), Ks[idx].to(trainer.device), size)
            loss = terms["nll"] if args.only == "log_scale" else terms["loss"]
            optimizer.zero_grad(set_to_none=True)
            loss.backward()
            optimizer.step()
            schedule.step()
            total += loss.item()
        mean = total / per_epoch
        l1 = "" if args.only else f" ({math.degrees(mean):.2f} deg L1)"
        print(f"heads: epoch {epoch}, loss {mean:.4f}{l1}")
    print("validation after:", trainer.evaluate())
    save_checkpoint(
        out,
        {
            "model": model.state_dict(),
            "model_config": to_dict(config.model),
            "config": to_dict(config),
            "step": 0,
            "epoch": 0,
        },
    )
    print(f"wrote {out}")


if __name__ == "__main__":
    main()
