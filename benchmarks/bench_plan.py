"""Planner speed: latent transitions/s of the planner's rollout against a plain batched MLP, and decisions/s.

    python benchmarks/bench_plan.py [--episodes 8] [--candidates 512] [--horizon 45] [--iterations 4]

Reference: a plain batched MLP rollout of FlowMo-WM's transition size (the
base F and drift R MLPs, [z, a] -> 344 -> 344 -> 112 and [z, a, c] -> 264 ->
264 -> 112, the pose head), no framework around it.  Then the planner's own
latent rollout (``model.rollout`` over all candidates of all episodes) and a
whole decision (encoding, every refinement round, scoring, refitting) of an
untrained FlowMo-WM (speed does not depend on the weights).
"""

import argparse
import time

import numpy as np
import torch
from torch import nn

from flowmo.config import default_config
from flowmo.models import build, model_section
from flowmo.plan.cell import planner_settings
from flowmo.plan.planner import CEMPlanner
from flowmo.plan.predictor import ModelPredictor
from flowmo.plan.tasks import Tracker, sample_task
from flowmo.seeding import rng_for


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--episodes", type=int, default=8)
    ap.add_argument("--candidates", type=int, default=512)
    ap.add_argument("--horizon", type=int, default=45)
    ap.add_argument("--iterations", type=int, default=4)
    ap.add_argument("--threads", type=int, default=2)
    ap.add_argument("--size", type=int, default=64)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    torch.manual_seed(0)
    cfg = default_config()
    model = build("flowmo", model_section(cfg, "flowmo")).eval()
    E, N, H = args.episodes, args.candidates, args.horizon
    B = E * N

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
        plain()
        t = time.perf_counter()
        plain()
        t_plain = time.perf_counter() - t
        model.rollout((z, c), a)
        t = time.perf_counter()
        model.rollout((z, c), a)
        t_model = time.perf_counter() - t
    print(f"{E} episodes x {N} candidates x {H} steps = {B * H:,} latent transitions per round")
    print(f"plain MLP rollout   : {B * H / t_plain:12,.0f} transitions/s")
    share = t_plain / t_model
    print(f"planner's rollout   : {B * H / t_model:12,.0f} transitions/s ({share:.0%} of plain; target >= 80%)")

    rng = rng_for(0, "bench-plan")
    insts = [sample_task("square", rng) for _ in range(E)]
    tracker = Tracker(insts)
    pred = ModelPredictor(model, ["triangle"] * E, args.size)
    state = np.zeros((E, 9))
    state[:, :3] = np.stack([t.start for t in insts])
    pred.observe(state)
    settings, _ = planner_settings({**cfg["plan"]["planner"], "candidates": N, "horizon": H,
                                     "iterations": args.iterations, "elites": max(1, N // 8)})
    planner = CEMPlanner(settings, np.zeros(E, dtype=bool), rng)
    planner.plan(pred, tracker.goals, tracker.idx, tracker.n_goals)
    t = time.perf_counter()
    reps = 2
    for _ in range(reps):
        pred.observe(state, np.zeros((E, 3)))
        planner.plan(pred, tracker.goals, tracker.idx, tracker.n_goals)
    t_dec = (time.perf_counter() - t) / reps
    rollout_share = args.iterations * t_model
    print(f"whole decision      : {t_dec:.3f} s for {E} episodes = {E / t_dec:.2f} episode-decisions/s; "
          f"rollouts {rollout_share:.3f} s, the rest (render, encode, sample, score, refit) "
          f"{t_dec / rollout_share - 1:+.0%} (target <= +20%)")


if __name__ == "__main__":
    main()
