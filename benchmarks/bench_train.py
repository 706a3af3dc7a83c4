"""Training speed: samples/s, FLOPs per step, GFLOP/s against this machine's matmul rate, and the step's
overhead over its encoder work; with ``--baseline DIR``, the speedup over another checkout in one run.

    python benchmarks/bench_train.py [--profile config/paper.yaml] [--models flowmo rssm] [--steps 5]
    python benchmarks/bench_train.py --baseline /tmp/old [--rounds 3]     # A, B, A, B, ...: minimum of each

For each model: the time of a whole training step (batch assembly and
rendering, encoder, temporal branches, the H-step rollout, loss, backward,
AdamW) against the encoder's forward and backward alone over the same
step's distinct frames (target: at most 1.25x), the FLOPs of one step
(torch.utils.flop_counter), its GFLOP/s beside a 2048^2 fp32 matmul's in the
same process (``baseline.matmul_gflops``), and training samples/s.  Uses the
profile's dataset size, image size, batch and device (a GPU if present and
the profile says auto).  Needs no dataset on disk: it simulates a few
episodes.  With ``--baseline`` each measurement runs in a fresh process,
this checkout's and the baseline's package in turn (``baseline.interleaved``).
"""

import argparse
import functools
import json
import sys
import time
from pathlib import Path

import numpy as np
import torch
from torch.utils.flop_counter import FlopCounterMode

from flowmo.config import REPO_ROOT, load
from flowmo.data import Dataset, build_episodes
from flowmo.device import resolve_device
from flowmo.models import MODELS, build
from flowmo.train import batch_windows, model_section, train_step
from flowmo.windows import WindowBatcher, draw_pool, window_index

sys.path.insert(0, str(Path(__file__).parent))
from baseline import CHILD, interleaved, matmul_gflops, without_baseline_args


def _step(model, opt, batcher, pool, batch, seed, w, k):
    """One training step exactly as flowmo.train runs it; returns its number of distinct frames."""
    windows = batch_windows(pool, k, batch, seed)
    train_step(model, opt, batcher, windows, w, 0.0)
    frames = windows[:, 1:2] + np.asarray(model.offsets)[None, :]
    return len(np.unique(windows[:, :1] * (batcher.steps + 1) + frames))


def measure(args) -> dict:
    """One measurement of every model: ``{model}/step_s`` (the mean step) and ``/steps_s`` (each timed
    step's), ``/frames``, ``/enc_s``, ``/gflop`` and the process's ``matmul_gflops``; prints a line per model
    unless ``args.quiet``."""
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
    out = {"matmul_gflops": matmul_gflops(), "batch": batch, "size": cfg["render"]["size"]}
    say = (lambda *a: None) if args.quiet else print
    say(f"profile {args.profile or 'default'}: image {cfg['render']['size']}, batch {batch}, H {horizon}, "
        f"device {device}, {torch.get_num_threads()} threads; fp32 matmul 2048^2: {out['matmul_gflops']:.0f} "
        f"GFLOP/s")
    say(f"{'model':8s} {'frames':>7s} {'step s':>8s} {'enc f+b s':>10s} {'ratio':>6s} {'samples/s':>10s} "
        f"{'GFLOP/step':>11s} {'GFLOP/s':>8s} {'of matmul':>9s}")
    for name in args.models:
        torch.manual_seed(0)
        model = build(name, model_section(cfg, name)).to(device).train()
        opt = torch.optim.AdamW(model.parameters(), lr=3e-4)
        w = cfg["train"]["loss"]
        step = functools.partial(_step, model, opt, batcher, pool, batch, cfg["seed"], w)

        for k in range(2):
            step(k)
        sync()
        n_frames, times = 0, []
        for k in range(2, 2 + args.steps):
            t = time.perf_counter()
            n_frames += step(k)
            sync()
            times.append(time.perf_counter() - t)
        t_step = sum(times) / args.steps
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
        gflop = fc.get_total_flops() / 1e9
        out.update({f"{name}/step_s": t_step, f"{name}/steps_s": times, f"{name}/frames": n_frames / args.steps,
                    f"{name}/enc_s": t_enc, f"{name}/gflop": gflop})
        say(f"{name:8s} {n_frames / args.steps:7.0f} {t_step:8.3f} {t_enc:10.3f} {t_step / t_enc:6.2f} "
            f"{batch / t_step:10.1f} {gflop:11.2f} {gflop / t_step:8.1f} {gflop / t_step / out['matmul_gflops']:9.0%}")
    return out


def compare(args, argv):
    """This checkout against ``--baseline``, interleaved in one run. A model's step time on each side is the
    mean over the timed steps (the same batches on both sides) of each step's fastest time over the rounds."""
    runs = interleaved(__file__, argv, args.baseline, args.rounds)
    this, base = runs["this"], runs["baseline"]
    mm = max(float(run["matmul_gflops"]) for r in runs.values() for run in r)
    print(f"{args.rounds} interleaved rounds, {args.threads} threads, profile {args.profile or 'default'}; "
          f"fp32 matmul 2048^2: {mm:.0f} GFLOP/s (the fastest of all its processes)")
    print(f"{'model':8s} {'GFLOP':>6s} {'baseline s':>10s} {'this s':>8s} {'speedup':>8s} "
          f"{'baseline GFLOP/s':>16s} {'this GFLOP/s':>12s} {'of matmul':>9s}")
    for name in args.models:
        tb, ta = (sum(map(min, zip(*(run[f"{name}/steps_s"] for run in r)))) / args.steps for r in (base, this))
        g = this[0][f"{name}/gflop"]
        print(f"{name:8s} {g:6.2f} {tb:10.3f} {ta:8.3f} {tb / ta:7.2f}x {g / tb:16.1f} {g / ta:12.1f} "
              f"{g / ta / mm:9.0%}")


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--profile", default=None, help="profile merged over config/config.yaml")
    ap.add_argument("--models", nargs="+", default=list(MODELS))
    ap.add_argument("--steps", type=int, default=5, help="timed steps (after 2 warm-up steps)")
    ap.add_argument("--episodes", type=int, default=64, help="episodes simulated for the benchmark")
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--batch", type=int, default=None, help="override the profile's batch")
    ap.add_argument("--baseline", default=None, help="another checkout of the project, timed interleaved")
    ap.add_argument("--rounds", type=int, default=3, help="with --baseline: measurements of each side")
    ap.add_argument(CHILD, dest="child", action="store_true", help=argparse.SUPPRESS)
    argv = sys.argv[1:]
    args = ap.parse_args(argv)
    args.quiet = args.child
    if args.baseline:
        return compare(args, without_baseline_args(argv))
    out = measure(args)
    if args.child:
        print(json.dumps(out))


if __name__ == "__main__":
    main()
