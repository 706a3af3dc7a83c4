"""Why better prediction need not plan better: each learned planner's model on its own executed actions.

    .venv/bin/python studies/plan_diagnostics/plan_diagnostics.py --configfile config/config.yaml \\
        --results results [--methods flowmo lewm] [--models DIR] [--csv out.csv]

For each learned method's planning cells under ``--results`` (``plan/<method>/<boat>/<task>/<flow>``), the
trajectories are replayed through the method's trained model (``--models``, default ``<results>/models``)
exactly as the planner saw them: the true poses rendered into the history, the executed commands as the
history's actions. At every planner decision (every ``plan.planner.replan_every`` steps) the model predicts
the next ``horizon`` steps under the commands that were then *executed*, and the prediction is compared with
the true positions. Printed, per method:

- open-loop position error at h = 1, 10, 20 and the planner's horizon on the executed sequences, beside the
  evaluation's pos@1 and pos@20 on the test windows (``<results>/eval/prediction.csv``);
- the same error at h = 10 by the distance to the active goal and by the boat's speed at the decision;
- the route cost (``flowmo.plan.planner.route_cost``) the model predicts for the executed sequence against
  the cost the true positions give, where the whole horizon was executed: their correlation and mean ratio;
- the commands the planner executed against the training data's: saturation (|u| > 0.95), mean |Δu| per
  step, lag-1 autocorrelation, and the share of each command's power below 0.05 cycles per step;
- what the planner needs of the model, its ranking of candidates: at every ``--rank-every`` steps, the
  planner's own kind of candidate set around the executed sequence (``plan.planner.candidates``, its
  coloured noise at its initial spread, the executed sequence as the first) is costed by the model and by the
  true simulator from the episode's true state (the episode re-simulated from its start under its recorded
  commands); printed are the mean Spearman correlation of the two costs over the candidates, and the regret:
  the true cost of the model's pick above the truly best candidate's, as a share of the true costs' spread.

Intervals are 95 % bootstrap over episodes. Reads results only; writes nothing but ``--csv``.
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np
import torch

from flowmo.checkpoints import load_model
from flowmo.config import load
from flowmo.data import load_dataset
from flowmo.evaluate import COLUMNS, bootstrap
from flowmo.io import write_csv
from flowmo.names import MODELS
from flowmo.plan.cell import cell_episodes, load_trajectories, planner_settings
from flowmo.plan.planner import coloured_noise, route_cost
from flowmo.plan.predictor import ModelPredictor
from flowmo.plan.tasks import Tracker
from flowmo.seeding import rng_for
from flowmo.sim import WORKSPACE, Dynamics, pose_targets

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the checkout: the studies' shared helper
from studies.common import read_rows

HORIZONS = (1, 10, 20)
DIST_BINS = (0.0, 1.0, 2.0, 4.0, np.inf)
SPEED_BINS = (0.0, 0.1, 0.3, np.inf)


def replay_cell(model, made, cfg, boat, task, flow, tr, rank_every):
    """One cell's episodes replayed through ``model`` as its planner saw them, each frame encoded once.

    Returns (decisions, ranked): per planner decision of a running episode (episode, error (horizon,) [m]
    NaN past the stop, distance to the active goal, speed, predicted and true route cost where the horizon
    was executed in full); per ranked decision (episode, Spearman correlation of the model's and the true
    candidate costs, regret share). The model sees the recorded poses; the ranking's true rollouts start from
    the episode re-simulated under its recorded commands (the velocities the file does not keep).
    """
    settings, replan_every = planner_settings(cfg["plan"]["planner"])
    K, Hp = settings.candidates, settings.horizon
    dt, substeps = float(cfg["sim"]["dt"]), int(cfg["sim"]["substeps"])
    instances, params, flows = cell_episodes(cfg, boat, task, flow)
    poses, actions, steps = tr["poses"].astype(np.float64), tr["actions"].astype(np.float64), tr["steps"]
    E, T = actions.shape[:2]
    tracker = Tracker(instances)  # the active goal, as the planner's own tracker advanced it
    goals, n_goals = tracker.goals, tracker.n_goals
    dyn = Dynamics([boat] * E, params, flows, dt, substeps)
    many = Dynamics([boat] * E * K, np.repeat(params, K, axis=0), [f for f in flows for _ in range(K)], dt, substeps)
    rng = rng_for(cfg["seed"], "diagnostics", "ranking", boat, task, flow)
    pred = ModelPredictor(model, [boat] * E, made["image_size"], hull_scale=made["hull_scale"])
    seen = np.zeros((E, 9))
    seen[:, :3] = poses[:, 0]
    true = seen.copy()
    pred.observe(seen, None)
    decisions, ranked = [], []
    for t in range(int(steps.max())):
        live, idx = t < steps, tracker.idx
        if t % replan_every == 0:
            n = min(Hp, T - t)
            seq = np.zeros((E, Hp, 3))
            seq[:, :n] = actions[:, t:t + n]
            p = pred(seq[:, None])[:, 0, 1:, :2] * WORKSPACE
            real = np.full((E, Hp, 2), np.nan)
            real[:, :n] = poses[:, t + 1:t + 1 + n, :2]
            valid = (t + np.arange(1, Hp + 1))[None] <= steps[:, None]
            err = np.where(valid, np.linalg.norm(p - real, axis=-1), np.nan)
            full = valid.all(axis=1)
            pc = route_cost(p[:, None], goals, idx, n_goals)[:, 0]
            tc = route_cost(np.nan_to_num(real)[:, None], goals, idx, n_goals)[:, 0]
            dist = np.linalg.norm(poses[:, t, :2] - goals[np.arange(E), idx], axis=-1)
            speed = np.linalg.norm(poses[:, t, :2] - poses[:, max(t - 1, 0), :2], axis=-1) / dt
            decisions += [(e, err[e], dist[e], speed[e], pc[e] if full[e] else np.nan, tc[e] if full[e] else np.nan)
                          for e in np.flatnonzero(live)]
        if rank_every and t % rank_every == 0 and t + Hp <= T:
            base = actions[:, t:t + Hp]
            cand = np.clip(base[:, None] + settings.init_std * coloured_noise(rng, (E, K, Hp, 3), settings.noise_beta),
                           -1.0, 1.0)
            cand[:, 0] = base
            if boat == "twin":
                cand[..., 2] = 0.0
            effort = settings.effort_weight * (cand ** 2).sum(axis=(2, 3))
            model_cost = route_cost(pred(cand)[:, :, 1:, :2] * WORKSPACE, goals, idx, n_goals) + effort
            true_pos = pose_targets(many.rollout(np.repeat(true, K, axis=0), cand.reshape(E * K, Hp, 3)))
            true_cost = route_cost(true_pos.reshape(E, K, Hp + 1, 4)[:, :, 1:, :2] * WORKSPACE, goals, idx,
                                   n_goals) + effort
            for e in np.flatnonzero(live):
                rm, rt = np.argsort(np.argsort(model_cost[e])), np.argsort(np.argsort(true_cost[e]))
                spread = true_cost[e].max() - true_cost[e].min()
                regret = (true_cost[e, np.argmin(model_cost[e])] - true_cost[e].min()) / max(spread, 1e-9)
                ranked.append((e, float(np.corrcoef(rm, rt)[0, 1]), regret))
        a = np.where(live[:, None], actions[:, t], 0.0)
        true = np.where(live[:, None], dyn.step(true, a), true)
        seen = seen.copy()
        seen[:, :3] = np.where(live[:, None], poses[:, t + 1], seen[:, :3])  # NaN after the stop: the last pose
        pred.observe(seen, a)
        tracker.update(seen[:, :2])
    return decisions, ranked


def ci(values, groups, seed, reps=1000):
    """Mean and 95 % bootstrap interval of the finite ``values``, resampling whole ``groups`` (episodes) under
    the master ``seed`` (``flowmo.evaluate.bootstrap``)."""
    values, groups = np.asarray(values, float), np.asarray(groups)
    ok = np.isfinite(values)
    if not ok.any():
        return np.nan, np.nan, np.nan
    mean, lo, hi = bootstrap(values[ok, None], groups[ok], reps, seed, "plan-diagnostics")
    return float(mean[0]), float(lo[0]), float(hi[0])


def action_stats(a: np.ndarray) -> dict:
    """Statistics of command sequences a (n, T, 3) (rows of finite, executed steps only)."""
    sat = float((np.abs(a) > 0.95).mean())
    du = float(np.abs(np.diff(a, axis=1)).mean())
    x = a - a.mean(axis=1, keepdims=True)
    lag1 = float((x[:, 1:] * x[:, :-1]).sum() / max((x * x).sum(), 1e-12))
    spec = np.abs(np.fft.rfft(x, axis=1)) ** 2
    f = np.fft.rfftfreq(a.shape[1])
    low = float(spec[:, (f > 0) & (f < 0.05)].sum() / max(spec[:, f > 0].sum(), 1e-12))
    return {"saturation": sat, "mean_abs_du": du, "lag1": lag1, "low_power": low}


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--configfile", action="append", required=True)
    ap.add_argument("--results", type=Path, default=Path("results"))
    ap.add_argument("--models", type=Path)
    ap.add_argument("--methods", nargs="+", default=list(MODELS), choices=MODELS)
    ap.add_argument("--csv", type=Path)
    ap.add_argument("--rank-every", type=int, default=30, help="steps between ranked decisions (0: none)")
    args = ap.parse_args()
    torch.set_num_threads(1)
    cfg = load(args.configfile)
    models = args.models or args.results / "models"
    horizon = int(cfg["plan"]["planner"]["horizon"])
    eval_rows = {}
    pred_csv = args.results / "eval" / "prediction.csv"
    if pred_csv.exists():
        for r in read_rows(pred_csv, ("model", *COLUMNS)):
            if r["metric"] == "position" and int(r["h"]) in (1, 20):
                eval_rows.setdefault(r["model"], {})[f"eval_pos@{r['h']}"] = round(float(r["mean"]), 3)
    train = load_dataset(args.results / "data" / "train")
    data_actions = np.asarray(train["actions"], dtype=np.float64)[:, :64]  # the same length as the planner's
    print("training data's commands:", {k: round(v, 3) for k, v in action_stats(data_actions).items()})
    out = []
    for method in args.methods:
        model, made = load_model(models / f"{method}.pt", expect_model=method, cfg=cfg)
        rows, executed, ranked = [], [], []
        for boat in cfg["sim"]["boats"]:
            for task in cfg["plan"]["tasks"]:
                for flow in cfg["plan"]["flows"]:
                    path = args.results / "plan" / method / boat / task / f"{flow}.trajectories.npz"
                    tr = load_trajectories(path)
                    key = f"{boat}/{task}/{flow}"
                    decisions, ranks = replay_cell(model, made, cfg, boat, task, flow, tr, args.rank_every)
                    rows += [(f"{key}/{r[0]}", boat, *r[1:]) for r in decisions]
                    ranked += [(f"{key}/{r[0]}", boat, *r[1:]) for r in ranks]
                    for e, n in enumerate(tr["steps"]):
                        if n >= 64:
                            executed.append(tr["actions"][e, :64].astype(np.float64))
        ep = np.array([r[0] for r in rows])
        err = np.stack([r[2] for r in rows])
        dist, speed = np.array([r[3] for r in rows]), np.array([r[4] for r in rows])
        pc, tc = np.array([r[5] for r in rows]), np.array([r[6] for r in rows])
        line = {"method": method, "decisions": len(rows)}
        for h in (*HORIZONS, horizon):
            m, lo, hi = ci(err[:, h - 1], ep, cfg["seed"])
            line[f"pos@{h}"] = round(float(m), 3)
            line[f"pos@{h}_ci"] = f"[{lo:.3f}, {hi:.3f}]"
        line.update(eval_rows.get(method, {}))
        for name, values, bins in (("dist", dist, DIST_BINS), ("speed", speed, SPEED_BINS)):
            for lo_b, hi_b in zip(bins[:-1], bins[1:]):
                sel = (values >= lo_b) & (values < hi_b)
                m, lo, hi = ci(err[sel, 9], ep[sel], cfg["seed"])
                line[f"pos@10|{name} {lo_b:g}-{hi_b:g}"] = f"{m:.3f} [{lo:.3f}, {hi:.3f}] n={int(sel.sum())}"
        ok = np.isfinite(pc) & np.isfinite(tc)
        line["cost_corr"] = round(float(np.corrcoef(pc[ok], tc[ok])[0, 1]), 3) if ok.sum() > 2 else np.nan
        line["cost_ratio_pred_true"] = round(float(np.mean(pc[ok] / np.maximum(tc[ok], 1e-9))), 3)
        for boat in cfg["sim"]["boats"]:
            sel = [r for r in ranked if r[1] == boat]
            if sel:
                for j, name in ((2, "spearman"), (3, "regret")):
                    m, lo, hi = ci([r[j] for r in sel], [r[0] for r in sel], cfg["seed"])
                    line[f"{name}|{boat}"] = f"{m:.3f} [{lo:.3f}, {hi:.3f}] n={len(sel)}"
        if executed:
            line.update({f"planner_{k}": round(v, 3) for k, v in action_stats(np.stack(executed)).items()})
        print(line, flush=True)
        out.append(line)
    if args.csv:
        keys = list(dict.fromkeys(k for line in out for k in line))
        write_csv(args.csv, keys, [[line.get(k, "") for k in keys] for line in out])


if __name__ == "__main__":
    main()
