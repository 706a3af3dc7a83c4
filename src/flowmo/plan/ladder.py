"""The planner's ladder: where a world model loses the planner's success (a diagnostic, not one of the paper's
methods; ``paper/PROTOCOL.md`` section 25).

The shared planner over the true simulator (the planner's ceiling, ``flowmo.plan.oracle``) is degraded one way at
a time, on the grid's paired episodes (the first ``plan.ladder.episodes`` of each cell of ``plan.tasks`` x
``plan.flows``), each error drawn from its own seed namespace (``("ladder", rung, boat, task, flow)``) so that the
planner's draws are the ceiling's own (``("planner", "ceiling", boat, task, flow)``). The rungs
(``flowmo.names.LADDER_RUNGS``), their sizes from ``plan.ladder``:

- ``pose``: the current pose off by one error per decision, the same for every candidate (``pose``: sigma per
  axis [m] and of the heading [rad]) -- an error common to all candidates;
- ``velocity``: that, and the velocity off too (``velocity``: sigma of surge and sway [m/s] and of the yaw rate
  [rad/s]) -- a common error that grows with the horizon;
- ``flow_hidden``: the planner's simulator has no flow, the world keeps it;
- ``candidate_1`` .. ``candidate_3``: each candidate's starting velocity off by a draw of its own
  (``candidate``: three sigma pairs as for ``velocity``) -- an error in the differences between candidates.

**Differential response.** What the planner needs of a model is the difference between candidates. At every
``plan.ladder.response_every``-th step of a running episode, a candidate set of the planner's own kind
(``plan.planner.candidates`` sequences of its coloured noise at its initial spread) is drawn around a base
sequence (candidate 0), and each candidate's position at h = 10, 20 and the planner's horizon, minus the base's,
is compared between the model (d^) and the true simulator (d), from the same true state:

- gain = sum d^ . d / sum |d|^2 (the model's displacement projected on the true one; 1 is right);
- explained share = 1 - sum |d^ - d|^2 / sum |d|^2 (1 is right; 0 is as good as predicting no difference);
- rank correlation: Spearman's rho between the model's and the true route costs over the candidates (the
  planner's own cost, ``flowmo.plan.planner.route_cost``);
- the true spread, sqrt(sum |d|^2 / count) [m].

Sums run over candidates and decisions, intervals are 95 % bootstrap over episodes. A rung measures it on its own
decisions (the base is the planner's plan); a learned model on the grid's own states, its learned cells'
trajectories replayed through it as its planner saw them (the base is the executed commands,
``replay_response``). The ceiling's response is exactly 1, 1 and 1.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np

from flowmo.errors import FlowmoError
from flowmo.io import read_csv_rows, write_csv
from flowmo.names import LADDER_RUNGS
from flowmo.plan.cell import grid_episodes, load_trajectories, planner_settings
from flowmo.plan.oracle import OraclePredictor
from flowmo.plan.planner import CEMPlanner, coloured_noise, route_cost
from flowmo.plan.runner import run_planned
from flowmo.plan.tasks import Tracker
from flowmo.seeding import rng_for
from flowmo.sim import WORKSPACE, Dynamics, make_flow, pose_targets

EPISODE_COLUMNS = ("rung", "boat", "task", "flow", "episode", "success", "final_distance", "steps")
RESPONSE_COLUMNS = ("entry", "boat", "task", "flow", "episode", "t", "h", "xd", "dd", "ee", "rank")
LADDER_COLUMNS = ("entry", "boat", "error", "episodes", "successes", "success_pct", "success_lo", "success_hi",
                  "h", "decisions", "gain", "gain_lo", "gain_hi", "explained", "explained_lo", "explained_hi",
                  "rank", "rank_lo", "rank_hi", "spread")


class LadderError(FlowmoError, ValueError):
    """A bad ladder request or a ladder file that is not what it should be."""


def check_rung(rung: str) -> None:
    if rung not in LADDER_RUNGS:
        raise LadderError(f"unknown ladder rung {rung!r}; expected one of {LADDER_RUNGS}")


def rung_error(lad: dict, rung: str) -> tuple[str, np.ndarray]:
    """The rung's kind of error and its sigmas: ("pose", [m, m, rad]), ("velocity", [m, m, rad, m/s, m/s,
    rad/s]), ("flow_hidden", []) or ("candidate", [m/s, m/s, rad/s])."""
    check_rung(rung)
    if rung == "pose":
        p, h = lad["pose"]
        return "pose", np.array([p, p, h], dtype=np.float64)
    if rung == "velocity":
        (p, h), (v, r) = lad["pose"], lad["velocity"]
        return "velocity", np.array([p, p, h, v, v, r], dtype=np.float64)
    if rung == "flow_hidden":
        return "flow_hidden", np.zeros(0)
    v, r = lad["candidate"][int(rung.rsplit("_", 1)[1]) - 1]
    return "candidate", np.array([v, v, r], dtype=np.float64)


def describe(lad: dict, rung: str) -> str:
    """The rung's error in words with its sizes (the table's "error" column)."""
    kind, s = rung_error(lad, rung)
    if kind == "pose":
        return f"pose off, common: sigma {s[0]:g} m, {s[2]:g} rad"
    if kind == "velocity":
        return f"pose and velocity off, common: sigma {s[0]:g} m, {s[2]:g} rad, {s[3]:g} m/s, {s[5]:g} rad/s"
    if kind == "flow_hidden":
        return "flow hidden from the planner"
    return f"each candidate's velocity off: sigma {s[0]:g} m/s, {s[2]:g} rad/s"


def _normal(blocks, tail: tuple) -> np.ndarray:
    """Standard normal draws (E, *tail): each block's rows from that block's generator ((generator, count)
    blocks of consecutive episodes, as ``CEMPlanner``'s)."""
    return np.concatenate([r.standard_normal((int(c), *tail)) for r, c in blocks])


class DegradedPredictor(OraclePredictor):
    """The true simulator as the planner's model (``OraclePredictor``), degraded as one rung of the ladder says.

    ``blocks`` are the error's generators, one (generator, count) per cell. A common error (``pose``,
    ``velocity``) is drawn once per observation, so every candidate and round of a decision shares it; a
    candidate's own error, per candidate and round.
    """

    def __init__(self, boat: str, params, flows, dt, substeps, candidates: int, kind: str, sigma, blocks):
        if kind == "flow_hidden":
            flows = [make_flow("none", np.random.default_rng(0), {})] * len(flows)
        super().__init__([boat] * len(flows), params, flows, dt, substeps, candidates)
        self.kind, self.sigma, self.blocks = kind, np.asarray(sigma, dtype=np.float64), blocks
        self.offset = None

    def observe(self, state, action=None) -> None:
        super().observe(state, action)
        if self.kind in ("pose", "velocity"):
            self.offset = _normal(self.blocks, (self.sigma.size,)) * self.sigma

    def start(self, N: int, blocks=None) -> np.ndarray:
        """The (E * N, 9) states the candidates start from: the observed state with this rung's error (new
        draws from ``blocks`` where given, else from the predictor's own)."""
        E = len(self.state)
        s0 = np.repeat(self.state, N, axis=0)
        if self.kind in ("pose", "velocity"):
            off = self.offset if blocks is None else _normal(blocks, (self.sigma.size,)) * self.sigma
            s0[:, :self.sigma.size] += np.repeat(off, N, axis=0)
        elif self.kind == "candidate":
            s0[:, 3:6] += _normal(blocks or self.blocks, (N, 3)).reshape(E * N, 3) * self.sigma
        return s0

    def predict(self, cand: np.ndarray, blocks=None) -> np.ndarray:
        E, N, Hp, _ = cand.shape
        traj = self.dyn.rollout(self.start(N, blocks), cand.reshape(E * N, Hp, 3))
        return pose_targets(traj).reshape(E, N, Hp + 1, 4)

    def __call__(self, cand: np.ndarray) -> np.ndarray:
        return self.predict(cand)


def response_horizons(horizon: int) -> tuple:
    """The horizons the differential response is reported at: 10, 20 and the planner's (each at most it)."""
    return tuple(sorted({min(10, horizon), min(20, horizon), int(horizon)}))


def response_candidates(base: np.ndarray, settings, twin: bool, blocks) -> np.ndarray:
    """(E, K, Hp, 3) candidates of the planner's kind around ``base`` (E, Hp, 3): candidate 0 is the base, the
    others its coloured noise at the initial spread, clipped; the twin's third command 0."""
    E, Hp, _ = base.shape
    K = settings.candidates
    noise = np.concatenate([coloured_noise(r, (int(c), K, Hp, 3), settings.noise_beta) for r, c in blocks])
    cand = np.clip(base[:, None] + settings.init_std * noise, -1.0, 1.0)
    cand[:, 0] = base
    if twin:
        cand[..., 2] = 0.0
    return cand


def response_terms(pred: np.ndarray, true: np.ndarray, cand: np.ndarray, goals, idx, n_goals, settings,
                   horizons) -> tuple[np.ndarray, np.ndarray, np.ndarray, np.ndarray]:
    """Per episode (E,), at each of ``horizons`` (E, len(horizons)): sum d^ . d, sum |d|^2 and sum |d^ - d|^2
    over the candidates other than the base, and Spearman's rho of the predicted and true route costs (E,).

    ``pred`` and ``true`` are normalized poses (E, K, Hp + 1, 4) of the candidates ``cand``.
    """
    pm, tm = pred[..., :2] * WORKSPACE, true[..., :2] * WORKSPACE
    hs = list(horizons)
    dp = pm[:, 1:, hs] - pm[:, :1, hs]
    dt = tm[:, 1:, hs] - tm[:, :1, hs]
    xd = (dp * dt).sum(axis=(1, 3))
    dd = (dt * dt).sum(axis=(1, 3))
    ee = ((dp - dt) ** 2).sum(axis=(1, 3))
    effort = settings.effort_weight * (cand ** 2).sum(axis=(2, 3))
    cp = route_cost(pm[:, :, 1:], goals, idx, n_goals) + effort
    ct = route_cost(tm[:, :, 1:], goals, idx, n_goals) + effort
    rp = np.argsort(np.argsort(cp, axis=1), axis=1).astype(np.float64)
    rt = np.argsort(np.argsort(ct, axis=1), axis=1).astype(np.float64)
    rp -= rp.mean(axis=1, keepdims=True)
    rt -= rt.mean(axis=1, keepdims=True)
    rank = (rp * rt).sum(axis=1) / np.sqrt((rp * rp).sum(axis=1) * (rt * rt).sum(axis=1))
    return xd, dd, ee, rank


def _response_rows(entry, boat, task, flows_of, episode_of, t, live, horizons, terms) -> list[list]:
    xd, dd, ee, rank = terms
    return [[entry, boat, task, flows_of[e], int(episode_of[e]), int(t), h, f"{xd[e, j]:.6e}", f"{dd[e, j]:.6e}",
             f"{ee[e, j]:.6e}", f"{rank[e]:.6f}"] for e in np.flatnonzero(live) for j, h in enumerate(horizons)]


def _episodes(cfg: dict, boat: str, task: str):
    """The ladder's episodes of (boat, task): the first ``plan.ladder.episodes`` of each family's cell, in
    ``plan.flows`` order; (instances, params, flows, each episode's family and number, the episodes per cell)."""
    cap = cfg["plan"]["ladder"]["episodes"]
    n = int(cfg["plan"]["episodes"]) if cap is None else min(int(cap), int(cfg["plan"]["episodes"]))
    insts, params, flows, _, fam = grid_episodes(cfg, boat, [task], cfg["plan"]["flows"], n)
    return insts, params, flows, fam, np.tile(np.arange(n), len(cfg["plan"]["flows"])), n


def _plan_rung_task(cfg: dict, rung: str, boat: str, task: str):
    """The rung's episodes of (``boat``, ``task``), the families of ``plan.flows`` planned together; (the episodes'
    results, their families and numbers, the response rows)."""
    lad = cfg["plan"]["ladder"]
    kind, sigma = rung_error(lad, rung)
    settings, replan_every = planner_settings(cfg["plan"]["planner"])
    every = int(lad["response_every"])
    dt, substeps = float(cfg["sim"]["dt"]), int(cfg["sim"]["substeps"])
    horizons = response_horizons(settings.horizon)
    insts, params, flows, fam, num, n = _episodes(cfg, boat, task)
    blocks = lambda *space: [(rng_for(cfg["seed"], *space, boat, task, f), n) for f in cfg["plan"]["flows"]]
    predictor = DegradedPredictor(boat, params, flows, dt, substeps, settings.candidates, kind, sigma,
                                  blocks("ladder", rung))
    truth = OraclePredictor([boat] * len(insts), params, flows, dt, substeps, settings.candidates)
    planner = CEMPlanner(settings, np.full(len(insts), boat == "twin"), blocks("planner", "ceiling"))
    noise, error = blocks("ladder-response", rung), blocks("ladder-response-error", rung)
    rows = []

    def on_plan(t, state, tracker, mean):
        if t % every:
            return
        cand = response_candidates(mean, settings, boat == "twin", noise)
        truth.observe(state)
        terms = response_terms(predictor.predict(cand, error), truth(cand), cand, tracker.goals,
                               tracker.idx, tracker.n_goals, settings, horizons)
        rows.extend(_response_rows(rung, boat, task, fam, num, t, ~tracker.done, horizons, terms))

    res = run_planned(predictor, planner, [boat] * len(insts), params, flows, insts, dt, substeps, replan_every,
                      on_plan=on_plan)
    return res, fam, num, rows


def run_rung(cfg: dict, rung: str, boat: str, log=print) -> tuple[list[list], list[list]]:
    """Plan the rung's episodes of ``boat`` (every task of ``plan.tasks``, its families together); (episode rows
    (EPISODE_COLUMNS), response rows (RESPONSE_COLUMNS))."""
    episode_rows, response_rows = [], []
    for task in cfg["plan"]["tasks"]:
        res, fam, num, rows = _plan_rung_task(cfg, rung, boat, task)
        response_rows += rows
        episode_rows += [[rung, boat, task, fam[e], int(num[e]), int(res["success"][e]),
                          f"{res['final_distance'][e]:.6f}", int(res["steps"][e])] for e in range(len(fam))]
        log(f"ladder {rung}/{boat}/{task}: success {int(res['success'].sum())}/{len(fam)} "
            f"({describe(cfg['plan']['ladder'], rung)})")
    return episode_rows, response_rows


def write_rung(cfg: dict, rung: str, boat: str, episodes, response, log=print) -> None:
    """Run one rung of ``boat`` and write its ``episodes`` and ``response`` CSVs (the response last)."""
    ep, resp = run_rung(cfg, rung, boat, log)
    write_csv(episodes, EPISODE_COLUMNS, ep)
    write_csv(response, RESPONSE_COLUMNS, resp)


def replay_response(cfg: dict, method: str, boat: str, model_file, cells, response, log=print) -> None:
    """The learned ``method``'s differential response on the grid's own states of ``boat``, into ``response``.

    Its learned cells' trajectories (``cells``: the folder ``plan/<method>/<boat>``, ``<task>/<flow>
    .trajectories.npz``, the first ``plan.ladder.episodes`` of each) are replayed through its model as its
    planner saw them: the recorded poses rendered into the history, the executed commands as its actions. At
    every ``response_every``-th step of a running episode the model and the true simulator cost candidates of
    the planner's kind around the next executed commands, from the episode's true state (re-simulated from its
    start under its recorded commands, for the velocities the file does not keep).
    """
    import torch

    from flowmo.checkpoints import load_model
    from flowmo.plan.predictor import ModelPredictor

    settings, _ = planner_settings(cfg["plan"]["planner"])
    every, Hp = int(cfg["plan"]["ladder"]["response_every"]), settings.horizon
    horizons = response_horizons(Hp)
    dt, substeps = float(cfg["sim"]["dt"]), int(cfg["sim"]["substeps"])
    model, made = load_model(model_file, expect_model=method, cfg=cfg)
    rows = []
    with torch.no_grad():
        for task in cfg["plan"]["tasks"]:
            insts, params, flows, fam, num, n = _episodes(cfg, boat, task)
            tr = [load_trajectories(Path(cells) / task / f"{flow}.trajectories.npz") for flow in cfg["plan"]["flows"]]
            for flow, t_ in zip(cfg["plan"]["flows"], tr):
                if len(t_["steps"]) < n:
                    raise LadderError(f"{Path(cells) / task / flow}.trajectories.npz: {len(t_['steps'])} episodes, "
                                      f"fewer than the ladder's {n}")
            poses = np.concatenate([t_["poses"][:n] for t_ in tr]).astype(np.float64)
            actions = np.concatenate([t_["actions"][:n] for t_ in tr]).astype(np.float64)
            steps = np.concatenate([t_["steps"][:n] for t_ in tr])
            E, T = actions.shape[:2]
            tracker = Tracker(insts)
            dyn = Dynamics([boat] * E, params, flows, dt, substeps)
            truth = OraclePredictor([boat] * E, params, flows, dt, substeps, settings.candidates)
            blocks = [(rng_for(cfg["seed"], "ladder-response", method, boat, task, f), n)
                      for f in cfg["plan"]["flows"]]
            pred = ModelPredictor(model, [boat] * E, made["image_size"], hull_scale=made["hull_scale"])
            seen = np.zeros((E, 9))
            seen[:, :3] = poses[:, 0]
            true = seen.copy()
            pred.observe(seen, None)
            for t in range(int(steps.max())):
                live = t < steps
                if t % every == 0:
                    base = np.zeros((E, Hp, 3))
                    k = min(Hp, T - t)
                    base[:, :k] = actions[:, t:t + k]
                    cand = response_candidates(base, settings, boat == "twin", blocks)
                    truth.observe(true)
                    terms = response_terms(pred(cand), truth(cand), cand, tracker.goals, tracker.idx,
                                           tracker.n_goals, settings, horizons)
                    rows += _response_rows(method, boat, task, fam, num, t, live, horizons, terms)
                a = np.where(live[:, None], actions[:, t], 0.0)
                true = np.where(live[:, None], dyn.step(true, a), true)
                seen = seen.copy()
                seen[:, :3] = np.where(live[:, None], poses[:, t + 1], seen[:, :3])
                pred.observe(seen, a)
                tracker.update(seen[:, :2])
            log(f"ladder response {method}/{boat}/{task}: {E} episodes replayed")
    write_csv(response, RESPONSE_COLUMNS, rows)


# ---- the ladder's summary -----------------------------------------------------------------------------------

def _read(path, columns) -> list[dict]:
    header, rows = read_csv_rows(path, LadderError)
    if tuple(header) != columns:
        raise LadderError(f"{path}: not a ladder file (columns {header}, expected {list(columns)})")
    return rows


def response_stats(rows: list[dict], horizons, candidates: int, n_boot: int, seed: int, name) -> dict:
    """{h: (decisions, gain, explained, rank, spread) with (lo, hi) intervals} of one entry's response rows."""
    from flowmo.stats import episode_resamples, percentile_interval

    out = {}
    for h in horizons:
        sel = [r for r in rows if int(r["h"]) == h]
        if not sel:
            continue
        keys = [f"{r['task']}/{r['flow']}/{r['episode']}" for r in sel]
        draws, inv = episode_resamples(keys, n_boot, seed, (*name, h))
        cols = np.array([[float(r[c]) for c in ("xd", "dd", "ee", "rank")] for r in sel])
        ones = np.ones((len(sel), 1))
        per = np.zeros((draws.shape[1], 5))
        np.add.at(per, inv, np.hstack([cols, ones]))  # per episode: sums and the count of decisions
        full = per.sum(axis=0)
        boot = draws @ per  # (B, 5)
        with np.errstate(divide="ignore", invalid="ignore"):
            gain, gb = full[0] / full[1], boot[:, 0] / boot[:, 1]
            expl, eb = 1 - full[2] / full[1], 1 - boot[:, 2] / boot[:, 1]
            rank, rb = full[3] / full[4], boot[:, 3] / boot[:, 4]
        out[h] = {"decisions": len(sel), "gain": (gain, *percentile_interval(gb)),
                  "explained": (expl, *percentile_interval(eb)), "rank": (rank, *percentile_interval(rb)),
                  "spread": float(np.sqrt(full[1] / (len(sel) * max(candidates - 1, 1))))}
    return out


def _success(rows) -> tuple[int, int]:
    return sum(int(r["success"]) for r in rows), len(rows)


def summarize_ladder(*paths, plan_summary, ceiling_summary, table, cfg: dict, log=print) -> str:
    """Every rung's episodes and response CSVs and every learned model's response CSV into the ladder's table
    ``table`` (LADDER_COLUMNS): per entry (the ceiling, each rung, each learned method) and boat, its success with
    the Wilson interval, and per horizon its differential response with bootstrap intervals. A learned method's
    success is its grid success over all its paired episodes (``plan_summary``), the ceiling's its cells'
    (``ceiling_summary``); the ceiling's response is 1 by definition."""
    from flowmo.names import BOATS, MODELS
    from flowmo.stats import wilson

    lad = cfg["plan"]["ladder"]
    horizons = response_horizons(int(cfg["plan"]["planner"]["horizon"]))
    episodes, responses = {}, {}
    for p in map(str, paths):
        if p.endswith(".response.csv"):
            for r in _read(p, RESPONSE_COLUMNS):
                responses.setdefault((r["entry"], r["boat"]), []).append(r)
        else:
            for r in _read(p, EPISODE_COLUMNS):
                episodes.setdefault((r["rung"], r["boat"]), []).append(r)
    grid = {}
    for path, methods in ((plan_summary, MODELS), (ceiling_summary, ("ceiling",))):
        header, rows = read_csv_rows(path, LadderError)
        for r in rows:
            if r["method"] in methods and r["task"] == "all" and r["flow"] == "all":
                grid[(r["method"], r["boat"])] = (int(r["successes"]), int(r["episodes"]))
    n_boot, seed = int(cfg["eval"]["bootstrap"]), int(cfg["seed"])
    K = int(cfg["plan"]["planner"]["candidates"])
    out = []

    def emit(entry, boat, error, k, n, stats):
        lo, hi = wilson(k, n)
        head = [entry, boat, error, n, k, f"{100 * k / n:.2f}", f"{100 * lo:.2f}", f"{100 * hi:.2f}"]
        for h in horizons:
            if stats is None:  # the ceiling: its model is the truth
                out.append(head + [h, "", *["1.0000"] * 3, *["1.0000"] * 3, *["1.0000"] * 3, ""])
                continue
            s = stats.get(h)
            if s is None:
                raise LadderError(f"{entry}/{boat}: no response rows at h = {h}")
            out.append(head + [h, s["decisions"], *(f"{v:.4f}" for v in s["gain"]),
                               *(f"{v:.4f}" for v in s["explained"]), *(f"{v:.4f}" for v in s["rank"]),
                               f"{s['spread']:.4f}"])

    for boat in BOATS:
        if ("ceiling", boat) not in grid:
            continue
        emit("ceiling", boat, "none (the true simulator)", *grid[("ceiling", boat)], None)
        for rung in LADDER_RUNGS:
            if (rung, boat) not in episodes:
                raise LadderError(f"no episodes of the ladder's rung {rung} for the {boat}")
            emit(rung, boat, describe(lad, rung), *_success(episodes[(rung, boat)]),
                 response_stats(responses.get((rung, boat), []), horizons, K, n_boot, seed, ("ladder", rung, boat)))
        for m in MODELS:
            if (m, boat) in responses:
                if (m, boat) not in grid:
                    raise LadderError(f"{plan_summary}: no {m} {boat} row, whose response the ladder has")
                emit(m, boat, "the learned world model", *grid[(m, boat)],
                     response_stats(responses[(m, boat)], horizons, K, n_boot, seed, ("ladder", m, boat)))
    text = write_csv(table, LADDER_COLUMNS, out)
    log(f"ladder: {len(out)} rows into {table}")
    return text


def mid_horizon(rows: list[dict]) -> int:
    """The horizon a ladder table's rows speak of in the table and the figure: 20, or the largest below it where
    the planner's horizon is shorter (the rows' own)."""
    hs = sorted({int(r["h"]) for r in rows})
    return max(h for h in hs if h <= 20) if any(h <= 20 for h in hs) else hs[0]
