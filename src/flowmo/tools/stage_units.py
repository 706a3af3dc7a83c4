"""One unit of each stage of a profile, timed, for `flowmo device-check` and studies/paper_scale (by hand).

Each ``unit_*`` function runs one unit of its stage through the package's own code (the same functions
the workflow's rules call) and returns a dict: ``wall_s`` of the unit, what the unit was, and how many
such units the whole stage of the profile holds (``units``), so that ``wall_s * units`` projects the
stage. Peak memory is the caller's to read: ``studies/paper_scale/paper_scale.py`` runs every unit in a process
of its own.

Models are used at their initialization (``flowmo.train``'s seeding): a unit's cost does not depend on
the weights. The tiny variant (``tiny_profile``) shrinks every size so that the whole set runs in about
a minute on 2 CPU cores (``flowmo device-check --cpu --tiny``, in the test suite).
"""

from __future__ import annotations

import math
import time
from pathlib import Path

import numpy as np
import torch

from flowmo.config import REPO_ROOT, _read_yaml, merge
from flowmo.data import generate_dataset, load_dataset
from flowmo.memory import peak_rss_bytes
from flowmo.models import MODELS, build, model_section
from flowmo.names import LOS_METHODS
from flowmo.seeding import int_seed_for, rng_for
from flowmo.windows import WindowBatcher, window_index

TINY = {
    "data": {"train_episodes": 24, "test_episodes": 8},
    "render": {"size": 32},
    "train": {"batch": 8, "pool": 512, "steps": 4, "log_every": 2, "checkpoint_every": 2},
    "eval": {"windows": 64, "batch": 32},
    "plan": {"episodes": 2, "planner": {"candidates": 16, "horizon": 10, "iterations": 2, "elites": 4,
                                        "carry_elites": 2, "replan_every": 5}},
}


def load_profile(*profiles, tiny: bool = False) -> dict:
    """config/config.yaml with the given profiles merged over it (validated where jsonschema is installed:
    a GPU machine's stock Python may not have it)."""
    paths = [REPO_ROOT / "config" / "config.yaml", *[Path(p) for p in profiles]]
    try:
        from flowmo.config import load

        cfg = load(paths)
    except ImportError:
        cfg = {}
        for p in paths:
            cfg = merge(cfg, _read_yaml(p))
    return merge(cfg, TINY) if tiny else cfg


def _timed(fn):
    t0 = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - t0


def _sync(device):
    if torch.device(device).type == "cuda":
        torch.cuda.synchronize(device)


def unit_data(cfg: dict, out: Path, split: str = "train") -> dict:
    """The whole split generated (simulated and written), as the workflow's rule does."""
    _, wall = _timed(lambda: generate_dataset(cfg, split, Path(out) / split, log=lambda *a: None))
    n = int(cfg["data"][f"{split}_episodes"])
    return {"wall_s": wall, "unit": f"the {split} split, {n} episodes x {cfg['data']['steps']} steps", "units": 1}


def _model(cfg, name, device):
    torch.manual_seed(int_seed_for(cfg["seed"], "init", name))
    return build(name, model_section(cfg, name)).to(device)


def unit_train_step(cfg: dict, data: Path, name: str, device="cpu", precision: str | None = None,
                    steps: int = 1) -> dict:
    """``steps`` training steps of ``name`` at the profile's batch and image size, through
    ``flowmo.train.fitting_step`` with the micro-batch ``train.micro_batch`` gives on ``device``."""
    from flowmo.train import batch_windows, fitting_step, micro_batch_for, set_precision
    from flowmo.windows import draw_pool

    tc = dict(cfg["train"])
    if precision:
        tc["precision"] = precision
    ds = load_dataset(Path(data) / "train", expect={"split": "train"})
    horizon = int(cfg["windows"]["horizon"])
    windows = window_index(ds.n_episodes, ds.steps, horizon)
    pool = draw_pool(windows, min(int(tc["pool"]), len(windows)), cfg["seed"], "train")
    net = _model(cfg, name, device).train()
    opt = torch.optim.AdamW(net.parameters(), lr=tc["lr"], weight_decay=tc["weight_decay"])
    batcher = WindowBatcher(ds, horizon, cfg["render"]["size"], device)
    size = int(cfg["render"]["size"])
    micro = micro_batch_for(tc, net, size, model_section(cfg, name), torch.device(device))
    autocast = set_precision(tc["precision"], torch.device(device))
    losses, walls, frames = [], [], []
    for step in range(steps):
        w = batch_windows(pool, step, int(tc["batch"]), cfg["seed"])
        frames.append(len(np.unique(w[:, :1] * (ds.steps + 1) + w[:, 1:] + np.asarray(net.offsets)[None])))
        _sync(device)
        t0 = time.perf_counter()
        with autocast():
            (loss, _, _), micro = fitting_step(net, opt, batcher, w, tc, name, step, micro, log=lambda *a: None)
        losses.append(float(loss))
        _sync(device)
        walls.append(time.perf_counter() - t0)
    return {"wall_s": float(np.mean(walls[1:] if len(walls) > 1 else walls)), "losses": losses,
            "unit": f"one step of {name}, batch {tc['batch']} at {size} px ({int(np.mean(frames))} distinct "
                    f"frames, micro-batches of {micro})", "micro_batch": micro,
            "samples_per_s": int(tc["batch"]) / float(np.mean(walls[1:] if len(walls) > 1 else walls)),
            "units": int(tc["steps"])}


def unit_eval_chunk(cfg: dict, data: Path, name: str, device="cpu") -> dict:
    """One evaluation chunk (``eval.batch`` held-out windows): encoded, then rolled out over the horizon."""
    from flowmo.evaluate import encode_all, eval_windows, rollout_all

    ds = load_dataset(Path(data) / "test", expect={"split": "test"})
    chunk = int(cfg["eval"]["batch"])
    windows = eval_windows(ds, cfg)[:chunk]
    net = _model(cfg, name, device).eval()
    batcher = WindowBatcher(ds, int(cfg["windows"]["horizon"]), cfg["render"]["size"], device)

    def run():
        state, fut, _ = encode_all(net, batcher, windows, chunk)
        rollout_all(net, state, fut, chunk)
        _sync(device)

    _, wall = _timed(run)
    n_windows = int(cfg["eval"]["windows"])
    # per model: the prediction and the probes' encoding; FlowMo-WM's ablation adds 3 contexts' rollouts
    passes = 2 if name != "flowmo" else 5
    return {"wall_s": wall, "unit": f"{len(windows)} windows of {name} at {cfg['render']['size']} px",
            "windows_per_s": len(windows) / wall, "units": math.ceil(n_windows / chunk) * passes}


def unit_probe_fit(cfg: dict, data: Path) -> dict:
    """One probe fit (standardized ridge, cross-validated penalty) at the profile's window count, on
    FlowMo-WM's z + c features (the widest fit after LeWorldModel's and the RSSM's latents: sizes below)."""
    from flowmo.evaluate import eval_windows
    from flowmo.probes import fit_probe, probe_targets

    ds = load_dataset(Path(data) / "test", expect={"split": "test"})
    windows = eval_windows(ds, cfg)
    y = probe_targets(ds, windows)["momentum"]
    width = int(cfg["models"]["rssm"]["deter"]) + int(cfg["models"]["rssm"]["stoch"])  # the widest features
    x = rng_for(cfg["seed"], "bench", "probe").standard_normal((len(windows), width))
    fit = windows[:, 0] % 2 == 0
    lo, hi, count = cfg["eval"]["probe_alphas"]
    _, wall = _timed(lambda: fit_probe(x[fit], y[fit], x[~fit], np.logspace(lo, hi, count)))
    # per model and feature set, 3 targets, and the bootstrap of R^2 (scored, not refitted)
    return {"wall_s": wall, "unit": f"one ridge fit, {int(fit.sum())} x {width} features (PlaNet/RSSM's width)",
            "units": 3 * (1 + 1 + 1 + 3)}


def decisions_per_method(cfg) -> int:
    """A learned method's planner decisions over the grid at most: each cell's step limit (episodes end
    earlier at success) over ``replan_every``, summed over boats, tasks and flow families."""
    from flowmo.plan.cell import cell_episodes

    every, total = int(cfg["plan"]["planner"]["replan_every"]), 0
    for boat in ("twin", "triangle"):
        for task in cfg["plan"]["tasks"]:
            instances, _, _ = cell_episodes(cfg, boat, task, cfg["plan"]["flows"][0], 1)
            total += math.ceil(instances[0].step_limit / every) * len(cfg["plan"]["flows"])
    return total


def unit_planning_decision(cfg: dict, name: str, device="cpu", boat="twin", task="square",
                           flow="vortex", flows=None, repeats: int = 1, rollout: str = "torch") -> dict:
    """One decision of the sampling planner for every episode of a cell at once (``plan.episodes``; of each of
    ``flows``' cells, planned as one batch, where given), at the profile's budget: the new frame rendered and
    encoded, then ``iterations`` rounds of ``candidates`` rollouts over ``horizon`` steps, as
    ``flowmo.plan.runner.run_planned`` does, its rollouts by ``rollout`` (``plan.rollout``). With ``repeats``
    above 1, the median of that many decisions after one untimed."""
    import statistics

    from flowmo.plan.cell import cell_episodes, planner_settings
    from flowmo.plan.planner import CEMPlanner
    from flowmo.plan.predictor import ModelPredictor
    from flowmo.plan.tasks import Tracker
    from flowmo.sim import STATE_DIM

    instances = [i for f in (flows or [flow]) for i in cell_episodes(cfg, boat, task, f)[0]]
    n = len(instances)
    net = _model(cfg, name, device).eval()
    predictor = ModelPredictor(net, [boat] * n, int(cfg["render"]["size"]), device=device, rollout=rollout)
    settings, _ = planner_settings(cfg["plan"]["planner"])
    planner = CEMPlanner(settings, np.full(n, boat == "twin"), rng_for(cfg["seed"], "bench", name))
    tracker = Tracker(instances)
    state = np.zeros((n, STATE_DIM))
    state[:, :3] = np.stack([t.start for t in instances])
    predictor.observe(state, None)
    if torch.device(device).type == "cuda" or repeats > 1:  # warm-up (allocator, kernels, the ONNX trace)
        planner.plan(predictor, tracker.goals, tracker.idx, tracker.n_goals)

    def decide():
        predictor.observe(state, np.zeros((n, 3)))
        planner.plan(predictor, tracker.goals, tracker.idx, tracker.n_goals)
        _sync(device)

    wall = statistics.median(_timed(decide)[1] for _ in range(max(1, repeats)))
    p = cfg["plan"]["planner"]
    return {"wall_s": wall, "unit": f"one decision of {name} for {n} episodes at {p['candidates']} x "
                                    f"{p['horizon']} x {p['iterations']}, rollouts by {rollout}",
            "decisions_per_s": 1.0 / wall, "units": decisions_per_method(cfg),
            "note": "decisions of one learned method over its 80 cells at most (each task's step limit; "
                    "episodes end earlier at success)"}


def unit_learned_job_decision(cfg: dict, name: str, repeats: int = 3) -> dict:
    """A decision of one learned planning job of the profile on the CPU: the episodes it plans at once (a boat
    and task's every flow family where ``plan.group_flows``, else one cell's), its rollouts by ``plan.rollout``;
    the median of ``repeats``."""
    flows = list(cfg["plan"]["flows"]) if cfg["plan"]["group_flows"] else None
    return unit_planning_decision(cfg, name, "cpu", flows=flows, repeats=repeats, rollout=cfg["plan"]["rollout"])


def unit_los_cell(cfg: dict, boat="twin", task="square", flow="vortex") -> dict:
    """One LOS cell: every episode of a (boat, task, flow) cell under PID/LOS."""
    from flowmo.plan.cell import run_cell

    _, wall = _timed(lambda: run_cell(cfg, "pid_los", boat, task, flow, log=lambda *a: None))
    cells = len(cfg["plan"]["tasks"]) * len(cfg["plan"]["flows"]) * 2 * len(LOS_METHODS)
    return {"wall_s": wall, "unit": f"pid_los/{boat}/{task}/{flow}, {cfg['plan']['episodes']} episodes",
            "units": cells}


def peak_gb(device="cpu") -> dict:
    out = {"peak_rss_gb": peak_rss_bytes() / 2 ** 30}
    if torch.device(device).type == "cuda":
        out["cuda_peak_gb"] = torch.cuda.max_memory_allocated(device) / 2 ** 30
    return out


__all__ = ["MODELS", "TINY", "load_profile", "unit_data", "unit_train_step", "unit_eval_chunk", "unit_probe_fit",
           "unit_planning_decision", "unit_learned_job_decision", "unit_los_cell", "peak_gb"]
