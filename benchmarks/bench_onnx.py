"""The planner's candidate rollout on ONNX Runtime against torch: speed, agreement, and what it gives a learned
decision (``plan.rollout``; PROTOCOL 21).

For each model (untrained: speed does not depend on the weights), the planner's own rollout,
``model.rollout(state, candidates)[0]``, is traced onto ONNX Runtime as the learned cells trace it
(``flowmo.plan.ort.OrtRollout``: ``torch.onnx.export``'s tracing exporter, no second implementation; one
thread, no spinning) and compared with torch on the same inputs: the poses' largest difference, reported in
multiples of float32's unit roundoff times the rollout's depth (the suite holds it to PROTOCOL 20's rule).
Then a whole decision of the default's grouped cell (``--episodes`` episodes, the planner's candidates,
horizon and rounds) is timed with torch, and the rollouts' share of it gives the decision's speedup ONNX
Runtime brings at most: 1 / (1 - share + share / r). The whole stage is measured by
``bench_cells.py --rollouts``.

    .venv/bin/python benchmarks/bench_onnx.py --threads 1
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

from flowmo.config import default_config
from flowmo.models import MODELS, build, model_section
from flowmo.plan.cell import planner_settings
from flowmo.plan.ort import OrtRollout
from flowmo.plan.planner import CEMPlanner
from flowmo.plan.predictor import ModelPredictor, _repeat
from flowmo.plan.tasks import Tracker, sample_task
from flowmo.seeding import rng_for
from flowmo.stats import UNIT_ROUNDOFF_32

sys.path.insert(0, str(Path(__file__).parent))
from baseline import best_of as fastest  # noqa: E402


def measure(name: str, cfg: dict, args) -> dict:
    torch.manual_seed(0)
    model = build(name, model_section(cfg, name)).eval()
    planner_cfg = cfg["plan"]["planner"]
    E, N, H = args.episodes, int(planner_cfg["candidates"]), int(planner_cfg["horizon"])
    rng = rng_for(0, "bench-onnx", name)
    insts = [sample_task("square", rng) for _ in range(E)]
    pred = ModelPredictor(model, ["triangle"] * E, int(cfg["render"]["size"]))
    true_state = np.zeros((E, 9))
    true_state[:, :3] = np.stack([t.start for t in insts])
    pred.observe(true_state)
    with torch.no_grad():
        state = model.encode_embeddings(pred.emb[:, pred.cols], pred.actions)
    state = _repeat(state, N)
    fut = torch.rand(E * N, H, 3) * 2 - 1
    with torch.no_grad():
        ref = model.rollout(state, fut)[0].numpy()
        t_torch = fastest(lambda: model.rollout(state, fut), args.repeats)
    traced = OrtRollout(model, state, fut, args.threads)
    got = traced(state, fut)
    t_ort = fastest(lambda: traced(state, fut), args.repeats)
    scale = np.abs(ref).max()
    diff = float(np.abs(got - ref).max())

    tracker = Tracker(insts)
    settings, _ = planner_settings(planner_cfg)
    planner = CEMPlanner(settings, np.zeros(E, dtype=bool), rng_for(0, "bench-onnx-planner", name))
    planner.plan(pred, tracker.goals, tracker.idx, tracker.n_goals)

    def decision():
        pred.observe(true_state, np.zeros((E, 3)))
        planner.plan(pred, tracker.goals, tracker.idx, tracker.n_goals)

    t_decision = fastest(decision, args.repeats)
    share = min(1.0, int(planner_cfg["iterations"]) * t_torch / t_decision)
    r = t_torch / t_ort
    return {"torch_s": t_torch, "ort_s": t_ort, "ratio": r, "decision_s": t_decision, "share": share,
            "stage": 1.0 / (1.0 - share + share / r), "diff": diff,
            "roundoffs": diff / (scale * UNIT_ROUNDOFF_32 * (H + 1))}


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--episodes", type=int, default=20, help="episodes of a decision (a grouped cell's: 20)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--models", nargs="+", default=list(MODELS), choices=MODELS)
    args = ap.parse_args()
    import onnxruntime as ort
    torch.set_num_threads(args.threads)
    cfg = default_config()
    print(f"onnxruntime {ort.__version__}, torch {torch.__version__}, {args.threads} thread(s), {args.episodes} "
          f"episodes x {cfg['plan']['planner']['candidates']} candidates x {cfg['plan']['planner']['horizon']} "
          f"steps")
    print("| model | torch rollout [s] | ONNX Runtime [s] | speedup | rollouts' share of a decision | "
          "stage speedup at most | largest difference [m-normalized] (unit roundoffs x depth) |")
    print("|---|---|---|---|---|---|---|")
    for name in args.models:
        m = measure(name, cfg, args)
        print(f"| {name} | {m['torch_s']:.4f} | {m['ort_s']:.4f} | {m['ratio']:.2f}x | {m['share']:.0%} | "
              f"{m['stage']:.2f}x | {m['diff']:.2e} ({m['roundoffs']:.2f}) |", flush=True)


if __name__ == "__main__":
    main()
