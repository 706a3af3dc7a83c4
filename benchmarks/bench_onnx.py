"""The planner's candidate rollout through ONNX Runtime against torch: speed, agreement, and what it would
give a learned cell (PROTOCOL 21's candidate; by hand, never a dependency of the workflow).

For each model (untrained: speed does not depend on the weights), the planner's own rollout,
``model.rollout(state, candidates)[0]``, is exported as it is written (``torch.onnx.export``; no second
implementation), run by ONNX Runtime on one thread without spinning, and compared with torch on the same
inputs: the poses' largest difference against the suite's float32 rule (PROTOCOL 20: a few unit roundoffs per
step of depth, here reported in multiples of float32's unit roundoff times the rollout's depth). Then a whole
decision of the default's grouped cell (``--episodes`` episodes, the planner's candidates, horizon and rounds)
is timed with torch, and the rollouts' share of it gives the stage speedup ONNX Runtime could at most bring:
1 / (1 - share + share / r). Needs ``onnxruntime``, ``onnx`` and ``onnxscript`` importable (not in the
project's requirements: ``pip install --target DIR onnxruntime onnx onnxscript`` and ``--site DIR``).

    .venv/bin/python benchmarks/bench_onnx.py --site /tmp/ortlib --threads 1
"""

from __future__ import annotations

import argparse
import sys
import tempfile
import time
from pathlib import Path

import numpy as np
import torch

from flowmo.config import default_config
from flowmo.models import MODELS, build, model_section
from flowmo.plan.cell import planner_settings
from flowmo.plan.planner import CEMPlanner
from flowmo.plan.predictor import ModelPredictor
from flowmo.plan.tasks import Tracker, sample_task
from flowmo.seeding import rng_for

UNIT_ROUNDOFF_32 = 2.0 ** -24


class Rollout(torch.nn.Module):
    """``model.rollout``'s poses from a flat tuple of state tensors and the candidates."""

    def __init__(self, model, tuple_state: bool):
        super().__init__()
        self.model, self.tuple_state = model, tuple_state

    def forward(self, *args):
        *state, fut = args
        return self.model.rollout(tuple(state) if self.tuple_state else state[0], fut)[0]


def fastest(fn, repeats: int) -> float:
    fn()
    best = float("inf")
    for _ in range(repeats):
        t = time.perf_counter()
        fn()
        best = min(best, time.perf_counter() - t)
    return best


def measure(name: str, cfg: dict, args, ort) -> dict:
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
    tuple_state = isinstance(state, tuple)
    parts = tuple(s.repeat_interleave(N, dim=0) for s in (state if tuple_state else (state,)))
    fut = torch.rand(E * N, H, 3) * 2 - 1
    wrapper = Rollout(model, tuple_state).eval()
    with torch.no_grad():
        ref = wrapper(*parts, fut).numpy()
        t_torch = fastest(lambda: wrapper(*parts, fut), args.repeats)

    with tempfile.TemporaryDirectory(prefix="bench_onnx-") as tmp:
        path = Path(tmp) / f"{name}.onnx"
        names = [f"state{i}" for i in range(len(parts))] + ["candidates"]
        with torch.no_grad():
            torch.onnx.export(wrapper, (*parts, fut), str(path), input_names=names, output_names=["poses"],
                              dynamo=True)
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = opts.inter_op_num_threads = args.threads
        opts.add_session_config_entry("session.intra_op.allow_spinning", "0")
        opts.graph_optimization_level = ort.GraphOptimizationLevel.ORT_ENABLE_ALL
        session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
        feed = {n: t.numpy() for n, t in zip(names, (*parts, fut))}
        got = session.run(None, feed)[0]
        t_ort = fastest(lambda: session.run(None, feed), args.repeats)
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
    ap.add_argument("--site", help="a folder holding onnxruntime, onnx and onnxscript (appended to sys.path)")
    ap.add_argument("--threads", type=int, default=1)
    ap.add_argument("--episodes", type=int, default=20, help="episodes of a decision (a grouped cell's: 20)")
    ap.add_argument("--repeats", type=int, default=5)
    ap.add_argument("--models", nargs="+", default=list(MODELS), choices=MODELS)
    args = ap.parse_args()
    if args.site:
        sys.path.append(args.site)
    try:
        import onnxruntime as ort
    except ImportError as e:
        raise SystemExit(f"onnxruntime is not importable ({e}); install it with onnx and onnxscript, see --site") from e
    torch.set_num_threads(args.threads)
    cfg = default_config()
    print(f"onnxruntime {ort.__version__}, torch {torch.__version__}, {args.threads} thread(s), {args.episodes} "
          f"episodes x {cfg['plan']['planner']['candidates']} candidates x {cfg['plan']['planner']['horizon']} "
          f"steps")
    print("| model | torch rollout [s] | ONNX Runtime [s] | speedup | rollouts' share of a decision | "
          "stage speedup at most | largest difference [m-normalized] (unit roundoffs x depth) |")
    print("|---|---|---|---|---|---|---|")
    for name in args.models:
        m = measure(name, cfg, args, ort)
        print(f"| {name} | {m['torch_s']:.4f} | {m['ort_s']:.4f} | {m['ratio']:.2f}x | {m['share']:.0%} | "
              f"{m['stage']:.2f}x | {m['diff']:.2e} ({m['roundoffs']:.2f}) |", flush=True)


if __name__ == "__main__":
    main()
