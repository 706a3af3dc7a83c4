"""Training speed: samples/s, FLOPs per step, and the step's overhead over its encoder work.

    python benchmarks/bench_train.py [--profile config/paper.yaml] [--models flowmo rssm] [--steps 5]

For each model: the time of a whole training step (batch assembly and
rendering, encoder, temporal branches, the H-step rollout, loss, backward,
AdamW) against the encoder's forward and backward alone over the same
step's distinct frames (target: at most 1.25x), the FLOPs of one step
(torch.utils.flop_counter), and training samples/s.  Uses the profile's
dataset size, image size, batch and device (a GPU if present and the profile
says auto).  Needs no dataset on disk: it simulates a few episodes.
"""

import argparse
import functools
import time

import numpy as np
import torch
from torch.utils.flop_counter import FlopCounterMode

from flowmo.config import REPO_ROOT, load
from flowmo.data import Dataset, build_episodes
from flowmo.device import resolve_device
from flowmo.models import MODELS, build
from flowmo.train import batch_windows, model_section, train_step
from flowmo.windows import WindowBatcher, draw_pool, window_index


def _step(model, opt, batcher, pool, batch, seed, w, k):
    """One training step exactly as flowmo.train runs it; returns its number of distinct frames."""
    windows = batch_windows(pool, k, batch, seed)
    train_step(model, opt, batcher, windows, w, 0.0)
    frames = windows[:, 1:2] + np.asarray(model.offsets)[None, :]
    return len(np.unique(windows[:, :1] * (batcher.steps + 1) + frames))


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default=None, help="profile merged over config/config.yaml")
    ap.add_argument("--models", nargs="+", default=list(MODELS))
    ap.add_argument("--steps", type=int, default=5, help="timed steps (after 2 warm-up steps)")
    ap.add_argument("--episodes", type=int, default=64, help="episodes simulated for the benchmark")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--batch", type=int, default=None, help="override the profile's batch")
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    paths = [REPO_ROOT / "config/config.yaml"] + ([args.profile] if args.profile else [])
    cfg = load(paths)
    cfg["data"]["train_episodes"] = args.episodes
    batch = args.batch or cfg["train"]["batch"]
    cols, _ = build_episodes(cfg, "train")
    ds = Dataset(None, {"n_episodes": args.episodes, "steps": cfg["data"]["steps"]}, cols)
    device = resolve_device(cfg["train"]["device"], "train.device")
    horizon = cfg["windows"]["horizon"]
    batcher = WindowBatcher(ds, horizon, cfg["render"]["size"], device)
    windows = window_index(args.episodes, cfg["data"]["steps"], horizon)
    pool = draw_pool(windows, min(len(windows), cfg["train"]["pool"]), cfg["seed"], "train")
    sync = torch.cuda.synchronize if device.type == "cuda" else (lambda: None)
    print(f"profile {args.profile or 'default'}: image {cfg['render']['size']}, batch {batch}, H {horizon}, "
          f"device {device}, {torch.get_num_threads()} threads")
    print(f"{'model':8s} {'frames':>7s} {'step s':>8s} {'enc f+b s':>10s} {'ratio':>6s} {'samples/s':>10s} "
          f"{'GFLOP/step':>11s}")
    for name in args.models:
        torch.manual_seed(0)
        model = build(name, model_section(cfg, name)).to(device).train()
        opt = torch.optim.AdamW(model.parameters(), lr=3e-4)
        w = cfg["train"]["loss"]
        step = functools.partial(_step, model, opt, batcher, pool, batch, cfg["seed"], w)

        for k in range(2):
            step(k)
        sync()
        t = time.perf_counter()
        n_frames = 0
        for k in range(2, 2 + args.steps):
            n_frames += step(k)
        sync()
        t_step = (time.perf_counter() - t) / args.steps
        # the encoder alone over the same number of distinct frames
        frames = batcher.batch(batch_windows(pool, 0, batch, cfg["seed"]), model.offsets)["frames"]
        model.encoder(frames).sum().backward()  # warm-up
        t = time.perf_counter()
        for _ in range(args.steps):
            model.encoder(frames).sum().backward()
        sync()
        t_enc = (time.perf_counter() - t) / args.steps * (n_frames / args.steps) / frames.shape[0]
        with FlopCounterMode(display=False) as fc:
            step(99)
        print(f"{name:8s} {n_frames / args.steps:7.0f} {t_step:8.3f} {t_enc:10.3f} {t_step / t_enc:6.2f} "
              f"{batch / t_step:10.1f} {fc.get_total_flops() / 1e9:11.2f}")


if __name__ == "__main__":
    main()
