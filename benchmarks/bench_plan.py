"""Planner speed: a learned planning decision's time and GFLOP/s against this machine's matmul rate, the
rollout's latent transitions/s against a plain batched MLP; with ``--baseline DIR``, the speedup over
another checkout in one run.

    python benchmarks/bench_plan.py                              # the default profile's budget
    python benchmarks/bench_plan.py --episodes 8 --candidates 512 --iterations 4 --size 64 --threads 2
    python benchmarks/bench_plan.py --baseline /tmp/old [--rounds 3]     # A, B, A, B, ...: minimum of each

Defaults are the default profile's learned cell: its episodes per cell (2), the planner's candidates,
horizon and refinement rounds (32 x 45 x 3), the image size (32 px) and the learned-cell rule's 1 thread.
Reference: a plain batched MLP rollout of FlowMo-WM's transition size (the base F and drift R MLPs,
[z, a] -> 344 -> 344 -> 112 and [z, a, c] -> 264 -> 264 -> 112, the pose head), no framework around it.
Then the planner's own latent rollout (``model.rollout`` over all candidates of all episodes) and a whole
decision (rendering and encoding the new frame, every refinement round, scoring, refitting) of an
untrained FlowMo-WM (speed does not depend on the weights), with its FLOPs (torch.utils.flop_counter).
With ``--baseline`` each measurement runs in a fresh process, this checkout's and the baseline's package
in turn (``baseline.interleaved``).
"""

import argparse
import json
import sys
from pathlib import Path

import numpy as np
import torch
from torch import nn
from torch.utils.flop_counter import FlopCounterMode

from flowmo.config import default_config
from flowmo.models import build, model_section
from flowmo.plan.cell import planner_settings
from flowmo.plan.planner import CEMPlanner
from flowmo.plan.predictor import ModelPredictor
from flowmo.plan.tasks import Tracker, sample_task
from flowmo.seeding import rng_for

sys.path.insert(0, str(Path(__file__).parent))
from baseline import CHILD, best_of, fastest, interleaved, matmul_gflops, without_baseline_args


def measure(args) -> dict:
    """One measurement: transitions/s of the plain MLP and of the model's rollout, a decision's seconds
    (fastest of ``args.decisions``) and GFLOP, and the process's ``matmul_gflops``."""
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    cfg = default_config()
    model = build("flowmo", model_section(cfg, "flowmo")).eval()
    E, N, H = args.episodes, args.candidates, args.horizon
    B = E * N
    out = {"matmul_gflops": matmul_gflops()}

    # plain reference with the same layer sizes
    F = nn.Sequential(nn.Linear(115, 344), nn.SiLU(), nn.Linear(344, 344), nn.SiLU(), nn.Linear(344, 112))
    R = nn.Sequential(nn.Linear(123, 264), nn.SiLU(), nn.Linear(264, 264), nn.SiLU(), nn.Linear(264, 112))
    head = nn.Sequential(nn.Linear(112, 128), nn.SiLU(), nn.Linear(128, 4))
    z, c, a = torch.randn(B, 112), torch.randn(B, 8), torch.rand(B, H, 3)
    with torch.no_grad():
        def plain():
            zz = z
            for h in range(H):
                za = torch.cat([zz, a[:, h]], 1)
                zz = zz + F(za) + R(torch.cat([za, c], 1)) - R(torch.cat([za, torch.zeros_like(c)], 1))
                head(zz)

        out["plain_s"] = best_of(plain, 3)
        out["rollout_s"] = best_of(lambda: model.rollout((z, c), a), 3)
    out["transitions"] = B * H

    rng = rng_for(0, "bench-plan")
    insts = [sample_task("square", rng) for _ in range(E)]
    tracker = Tracker(insts)
    pred = ModelPredictor(model, ["triangle"] * E, args.size)
    state = np.zeros((E, 9))
    state[:, :3] = np.stack([t.start for t in insts])
    pred.observe(state)
    settings, _ = planner_settings({**cfg["plan"]["planner"], "candidates": N, "horizon": H,
                                     "iterations": args.iterations, "elites": min(args.elites, N)})
    planner = CEMPlanner(settings, np.zeros(E, dtype=bool), rng)
    planner.plan(pred, tracker.goals, tracker.idx, tracker.n_goals)

    def decision():
        pred.observe(state, np.zeros((E, 3)))
        planner.plan(pred, tracker.goals, tracker.idx, tracker.n_goals)

    out["decision_s"] = best_of(decision, args.decisions, warmup=False)  # the plan() above was its warm-up
    with FlopCounterMode(display=False) as fc:
        decision()
    out["decision_gflop"] = fc.get_total_flops() / 1e9
    return out


def report(args, out):
    E, N, H = args.episodes, args.candidates, args.horizon
    print(f"{E} episodes x {N} candidates x {H} steps x {args.iterations} rounds, {args.size} px, "
          f"{args.threads} thread(s); fp32 matmul 2048^2: {out['matmul_gflops']:.0f} GFLOP/s")
    print(f"plain MLP rollout   : {out['transitions'] / out['plain_s']:12,.0f} transitions/s")
    share = out["plain_s"] / out["rollout_s"]
    print(f"planner's rollout   : {out['transitions'] / out['rollout_s']:12,.0f} transitions/s "
          f"({share:.0%} of plain; target >= 80%)")
    rollouts = args.iterations * out["rollout_s"]
    rate = out["decision_gflop"] / out["decision_s"]
    print(f"whole decision      : {out['decision_s']:.3f} s for {E} episodes, {out['decision_gflop']:.2f} GFLOP, "
          f"{rate:.1f} GFLOP/s ({rate / out['matmul_gflops']:.0%} of matmul); rollouts {rollouts:.3f} s, the rest "
          f"(render, encode, sample, score, refit) {out['decision_s'] / rollouts - 1:+.0%} (target <= +20%)")


def compare(args, argv):
    runs = interleaved(__file__, argv, args.baseline, args.rounds)
    mm = max(float(run["matmul_gflops"]) for r in runs.values() for run in r)  # the fastest of all processes
    print(f"{args.rounds} interleaved rounds; {args.episodes} episodes x {args.candidates} x {args.horizon} x "
          f"{args.iterations}, {args.size} px, {args.threads} thread(s); fp32 matmul 2048^2: {mm:.0f} GFLOP/s")
    g = runs["this"][0]["decision_gflop"]
    for key, what in (("decision_s", "decision"), ("rollout_s", "rollout over candidates")):
        tb, ta = fastest(runs["baseline"], key), fastest(runs["this"], key)
        extra = f", {g / tb:.1f} -> {g / ta:.1f} GFLOP/s ({g / ta / mm:.0%} of matmul)" if key == "decision_s" else ""
        print(f"{what:24s}: baseline {tb:.4f} s, this {ta:.4f} s, speedup {tb / ta:.2f}x{extra}")


def main():
    cfg = default_config()
    planner = cfg["plan"]["planner"]
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=int(cfg["plan"]["episodes"]))
    ap.add_argument("--candidates", type=int, default=int(planner["candidates"]))
    ap.add_argument("--horizon", type=int, default=int(planner["horizon"]))
    ap.add_argument("--iterations", type=int, default=int(planner["iterations"]))
    ap.add_argument("--elites", type=int, default=int(planner["elites"]))
    ap.add_argument("--size", type=int, default=int(cfg["render"]["size"]))
    ap.add_argument("--threads", type=int, default=1, help="the learned-cell rule's threads")
    ap.add_argument("--decisions", type=int, default=5, help="timed decisions (the fastest is kept)")
    ap.add_argument("--baseline", default=None, help="another checkout of the project, timed interleaved")
    ap.add_argument("--rounds", type=int, default=3, help="with --baseline: measurements of each side")
    ap.add_argument(CHILD, dest="child", action="store_true", help=argparse.SUPPRESS)
    argv = sys.argv[1:]
    args = ap.parse_args(argv)
    if args.baseline:
        return compare(args, without_baseline_args(argv))
    out = measure(args)
    if args.child:
        print(json.dumps(out))
    else:
        report(args, out)


if __name__ == "__main__":
    main()
