"""Learning curves of the world models: held-out pose errors against training step (by hand).

Trains one model with ``flowmo.train.train`` itself (the same initialization, sampler, loss and step), at
the profile's recipe with the changes given on the command line, and every ``--every`` steps scores
``--windows`` held-out windows of the test split (the first of the evaluation's windows): current-pose
error pos@0 (the pose head on the encoded history, h = 0), pos@1, pos@20 and heading@1. Needs a generated
dataset (``snakemake --cores 2 results/data/train results/data/test``). Prints one line per score and,
with ``--csv``, writes them.

    .venv/bin/python studies/perception/learning_curves.py --model flowmo --steps 600 --every 100
    .venv/bin/python studies/perception/learning_curves.py --model rssm --size 64 --lr 1e-3 --warmup 100 \\
        --decay cosine
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from flowmo.config import REPO_ROOT
from flowmo.data import load_dataset
from flowmo.evaluate import encode_all, eval_windows, heading_error, position_error, rollout_all
from flowmo.io import write_csv
from flowmo.models import MODELS
from flowmo.render import hull_scale_for
from flowmo.train import train
from flowmo.windows import WindowBatcher

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the checkout: the studies' shared helper
from studies.common import load_profiles, profile_option

COLUMNS = ("model", "size", "lr", "warmup", "decay", "batch", "step", "pos0", "pos1", "pos20", "heading1", "wall_s")


def score(net, batcher, windows, chunk=256) -> tuple[float, float, float, float]:
    """Mean pos@0, pos@1, pos@20 [m] and heading@1 [rad] over ``windows``."""
    net.eval()
    state, fut, target = encode_all(net, batcher, windows, chunk)
    pred = rollout_all(net, state, fut, chunk)
    net.train()
    pos, head = position_error(pred, target).mean(axis=0), heading_error(pred, target).mean(axis=0)
    return float(pos[0]), float(pos[1]), float(pos[20]), float(head[1])


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--model", choices=MODELS, required=True)
    profile_option(ap)
    ap.add_argument("--data", default=str(REPO_ROOT / "results" / "data"), help="folder of the train/test splits")
    ap.add_argument("--size", type=int, help="render.size (default: the profile's)")
    ap.add_argument("--lr", type=float, help="train.lr")
    ap.add_argument("--warmup", type=int, help="train.warmup")
    ap.add_argument("--decay", choices=["none", "cosine"], help="train.decay")
    ap.add_argument("--batch", type=int, help="train.batch")
    ap.add_argument("--steps", type=int, help="train.steps (the cosine's length too)")
    ap.add_argument("--position-scale", type=float, help="train.loss.position_scale [m]")
    ap.add_argument("--hull-scale", help="render.hull_scale: a number, or auto (the profile's own by default)")
    ap.add_argument("--every", type=int, default=200)
    ap.add_argument("--windows", type=int, default=256, help="held-out windows scored")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--csv", help="write the scores here")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    cfg = load_profiles(args.profile)
    tc = cfg["train"]
    for key in ("lr", "warmup", "decay", "batch", "steps"):
        if getattr(args, key) is not None:
            tc[key] = getattr(args, key)
    if args.position_scale:
        tc["loss"]["position_scale"] = args.position_scale
    size = args.size or int(cfg["render"]["size"])
    cfg["render"]["size"] = size
    if args.hull_scale is not None:
        cfg["render"]["hull_scale"] = args.hull_scale if args.hull_scale == "auto" else float(args.hull_scale)
    test_ds = load_dataset(f"{args.data}/test", expect={"split": "test"})
    held_out = eval_windows(test_ds, cfg)[: args.windows]
    test_batcher = WindowBatcher.for_config(test_ds, cfg, "cpu")
    name = args.model
    print(f"{name}: {size} px (hull drawn {hull_scale_for(cfg['render']):g}x), lr {tc['lr']}, "
          f"warm-up {tc['warmup']}, decay {tc['decay']}, batch {tc['batch']}, "
          f"{tc['steps']} steps; {len(held_out)} held-out windows", flush=True)
    rows, clock = [], {"t0": time.perf_counter(), "scoring": 0.0}

    def on_step(done, net):
        t = time.perf_counter()
        wall = t - clock["t0"] - clock["scoring"]
        rng = torch.get_rng_state()
        pos0, pos1, pos20, head1 = score(net, test_batcher, held_out)
        torch.set_rng_state(rng)
        rows.append([name, size, tc["lr"], tc["warmup"], tc["decay"], tc["batch"], done,
                     *(f"{v:.4f}" for v in (pos0, pos1, pos20, head1)), f"{wall:.0f}"])
        print(f"{name} step {done:5d}: pos@0 {pos0:.3f} m, pos@1 {pos1:.3f} m, pos@20 {pos20:.3f} m, "
              f"heading@1 {head1:.3f} rad ({wall:.0f} s training)", flush=True)
        clock["scoring"] += time.perf_counter() - t

    with tempfile.TemporaryDirectory(prefix="learning_curves-") as tmp:
        train(name, cfg, f"{args.data}/train", f"{tmp}/{name}.pt", f"{tmp}/metrics.csv", f"{tmp}/ckpt",
              log=lambda *a: None, every=args.every, on_step=on_step)
    if args.csv:
        write_csv(args.csv, COLUMNS, rows)
    return np.array(rows)


if __name__ == "__main__":
    main()
