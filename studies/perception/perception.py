"""How fast perception can be learned here: the shared encoder and pose head alone, on single frames (by hand).

The reference for the world models' learning curves (PROTOCOL section 18): the shared CoordConv encoder
(``flowmo.models.layers.Encoder``) and pose head regress the current pose (x/10, y/10, cos psi, sin psi)
of single frames, drawn at uniform random poses in the workspace, either boat. Prints the held-out position
error [m] and heading error [rad] (means over 1,024 fixed frames) every ``--every`` steps, and the time.

    .venv/bin/python studies/perception/perception.py                    # 32 px, lr 3e-4, as the default
    .venv/bin/python studies/perception/perception.py --hull-scale 4     # the hull drawn 4x its size
    .venv/bin/python studies/perception/perception.py --size 24 --hull-scale auto   # the pixels of 160 px
    .venv/bin/python studies/perception/perception.py --size 64 --lr 1e-3 --warmup 100 --decay cosine
"""

from __future__ import annotations

import argparse
import dataclasses
import time

import numpy as np
import torch
from torch import nn

from flowmo.config import default_config
from flowmo.evaluate import heading_error, position_error
from flowmo.models.layers import Encoder, PoseHead
from flowmo.render import hull_scale_for, render
from flowmo.seeding import int_seed_for, rng_for
from flowmo.sim import BOATS, MORPHOLOGIES
from flowmo.train import lr_at

POSITION_SCALE = default_config()["train"]["loss"]["position_scale"]


def frames(rng, n, size, hull_scale=1.0):
    poses = np.c_[rng.uniform(0.5, 9.5, (n, 2)), rng.uniform(-np.pi, np.pi, n)]
    boats = rng.integers(0, len(BOATS), n)
    target = np.c_[poses[:, :2] / 10.0, np.cos(poses[:, 2]), np.sin(poses[:, 2])]
    return torch.from_numpy(render(poses, boats, size, hull_scale)), torch.tensor(target, dtype=torch.float32)


def errors(pred, target):
    """Mean position [m] and heading [rad] errors, as the evaluation scores them."""
    pred, target = pred.double().numpy(), target.double().numpy()
    return float(position_error(pred, target).mean()), float(heading_error(pred, target).mean())


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--size", type=int, default=32)
    ap.add_argument("--lr", type=float, default=3e-4)
    ap.add_argument("--batch", type=int, default=32)
    ap.add_argument("--steps", type=int, default=1500)
    ap.add_argument("--every", type=int, default=250)
    ap.add_argument("--warmup", type=int, default=0)
    ap.add_argument("--decay", choices=["none", "cosine"], default="none")
    ap.add_argument("--pool", type=int, default=2, help="the adaptive pooling's output grid")
    ap.add_argument("--no-norm", action="store_true", help="without the per-channel GroupNorm in the encoder")
    ap.add_argument("--norm-layers", type=int, default=4, help="the GroupNorm after the first N convolutions only")
    ap.add_argument("--bow-cut", type=float, help="body x beyond which the hull is the heading mark, both boats "
                    "(default: flowmo.sim.vehicles' own)")
    ap.add_argument("--hull-scale", default="1", help="the hull drawn this many times its size, or 'auto' "
                    "(render.hull_scale: as many pixels as at the paper's 160 px)")
    ap.add_argument("--position-scale", type=float, default=float(POSITION_SCALE),
                    help="metres per unit of position in the loss (default: the default profile's "
                    "train.loss.position_scale)")
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    hull_scale = hull_scale_for({"size": args.size,
                                 "hull_scale": "auto" if args.hull_scale == "auto" else float(args.hull_scale)})
    torch.set_num_threads(args.threads)
    if args.bow_cut is not None:
        for boat, m in MORPHOLOGIES.items():
            MORPHOLOGIES[boat] = dataclasses.replace(m, bow_cut=args.bow_cut)
    torch.manual_seed(int_seed_for(0, "perception-init"))
    enc = Encoder(pool=args.pool)
    if args.no_norm or args.norm_layers < 4:
        keep = 0 if args.no_norm else args.norm_layers
        norms = [i for i, m in enumerate(enc.conv) if isinstance(m, nn.GroupNorm)]
        enc.conv = nn.Sequential(*[m for i, m in enumerate(enc.conv) if i not in norms[keep:]])
    head = PoseHead(enc.embed)
    params = [*enc.parameters(), *head.parameters()]
    opt = torch.optim.AdamW(params, lr=args.lr, weight_decay=0.01)
    test_x, test_y = frames(rng_for(0, "perception-test"), 1024, args.size, hull_scale)
    rng = rng_for(0, "perception-train")
    norm = 0 if args.no_norm else args.norm_layers
    print(f"size {args.size}, lr {args.lr}, batch {args.batch}, warm-up {args.warmup}, decay {args.decay}, "
          f"pool {args.pool}, norm {norm} layers, bow cut {args.bow_cut}, hull drawn {hull_scale:g}x, "
          f"positions in the loss at {args.position_scale:g} m: "
          f"{sum(p.numel() for p in params):,} parameters")
    # the targets' positions are x / 10: in the loss, residuals in units of position_scale metres
    unit = torch.tensor([10.0 / args.position_scale] * 2 + [1.0, 1.0])
    t0 = time.perf_counter()
    for step in range(args.steps):
        for g in opt.param_groups:
            g["lr"] = lr_at(step, {"lr": args.lr, "warmup": args.warmup, "decay": args.decay, "steps": args.steps})
        x, y = frames(rng, args.batch, args.size, hull_scale)
        loss = (((head(enc(x)) - y) * unit) ** 2).sum(dim=1).mean()
        opt.zero_grad(set_to_none=True)
        loss.backward()
        opt.step()
        if (step + 1) % args.every == 0:
            with torch.no_grad():
                pos, heading = errors(head(enc(test_x)), test_y)
            print(f"step {step + 1:5d}: pos {pos:.3f} m, heading {heading:.3f} rad ({time.perf_counter() - t0:.0f} s)",
                  flush=True)


if __name__ == "__main__":
    main()
