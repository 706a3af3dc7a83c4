"""The claims check: every quantitative claim of the paper, how well this run reproduces it and how sure it is
(``results/claims.csv``, ``results/claims.md``).

One row of ``claims()`` per claim, naming its source file and its statistic. A claim has an *effect*, a signed
quantity that is positive where the paper's direction holds (FlowMo-WM's margin over the closest model, an
ablation's rise in error, a probe's R^2 above near zero), and *values*, the paper's numbers it is judged
against. Its verdict (``verdict``):

* **reproduced**: the effect's 95 % interval lies above zero, and every value is within its tolerance
  (``TOLERANCES``) of the paper's;
* **direction**: the effect is significant, but a value lies outside its tolerance, or the run's protocol for
  the claim is not the paper's (``PROTOCOLS``), so its values are not comparable;
* **inconclusive**: the effect's interval spans zero;
* **contradicted**: the interval lies below zero: significant the other way.

A claim without a direction (a Table 1 entry, a count, a parameter count) is a value alone: reproduced within
tolerance; contradicted where its whole interval lies outside the tolerance band; inconclusive otherwise; and
*not comparable* where the run's protocol for it is not the paper's.

Intervals: a paired bootstrap over test episodes for prediction and ablations (every model and context meets
the same windows: one resample serves all), the probes' own bootstrap over held-out episodes, and for planning
a bootstrap over the shared episodes, stratified by cell and paired across methods (every method meets the
same episodes), with exact McNemar tests for each pair the paper ranks and Wilson intervals on success rates.
``eval.bootstrap`` resamples, seeded from the master seed.
"""

from __future__ import annotations

import json
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from flowmo import paper_values as P
from flowmo.config import REPO_ROOT, load
from flowmo.figures.common import FigureError, read_csv
from flowmo.io import atomic_write_text, write_csv
from flowmo.names import BOATS, FLOW_FAMILIES, LABELS, LOS_METHODS, METHODS, MODELS, TASKS, reported_horizon
from flowmo.stats import boot_episode_mean, episode_resamples, mcnemar, percentile_interval, stratified_draws, wilson

#: Tolerance of each kind of value: (tolerance, relative?, why).
TOLERANCES = {
    "prediction": (0.25, True, "errors of a retrained model vary with seed and hardware; a quarter keeps the "
                               "paper's ordering gaps (15-30 %) distinguishable"),
    "ablation": (0.25, True, "as for prediction: the same model's errors under another context"),
    "r2": (0.15, False, "R^2 is bounded and compared absolutely; 0.15 separates 'substantial' from 'near zero'"),
    "success": (5.0, False, "points: about twice the 95 % Wilson half-width at the paper's 2,000 episodes"),
    "distance": (0.25, True, "final distance mixes near-goal and failed episodes, so it moves more than success"),
    "energy": (0.30, True, "energy is sum ||a||^2, quadratic in the commands: the noisiest of the four columns"),
    "steps": (0.20, True, "steps to success are bounded by the step limit and vary less than energy"),
    "params": (0.001, True, "the architectures are specified: counts must agree to 0.1 %"),
    "count": (0.0, False, "protocol counts are exact"),
}
#: The config paths on which a claim's value depends (sample sizes aside): its values are comparable with the
#: paper's only where the run's config equals the paper profile's on all of them.
_LEARNED = ("sim", "data", "render", "windows", "models", "train.steps", "train.batch", "train.pool", "train.lr",
            "train.warmup", "train.decay", "train.weight_decay", "train.grad_clip", "train.loss")
PROTOCOLS = {
    "learned": _LEARNED,
    "planning": (*_LEARNED, "plan.tasks", "plan.flows", "plan.planner", "plan.overrides"),
    "los": ("sim", "plan.tasks", "plan.flows"),
    "params": ("models",),
    "counts": ("data", "windows", "train.pool", "eval.windows", "plan.episodes", "plan.tasks", "plan.flows"),
}
PROFILES = {"default": ("config/config.yaml",), "paper": ("config/config.yaml", "config/paper.yaml"),
            "test": ("config/config.yaml", "config/test.yaml")}
NEAR_ZERO = 0.1  # a probe R^2 below this is "near-zero"
VERDICTS = ("reproduced", "direction", "inconclusive", "contradicted", "not comparable")
LEVEL = 0.95


# ---- statistics -------------------------------------------------------------------------------------------

@dataclass(frozen=True)
class Est:
    """A number and its 95 % interval."""

    value: float
    lo: float
    hi: float

    def text(self, fmt="{:.3f}") -> str:
        if not np.isfinite(self.value):
            return "n/a"
        if self.lo == self.hi == self.value:
            return fmt.format(self.value)
        return f"{fmt.format(self.value)} [{fmt.format(self.lo)}, {fmt.format(self.hi)}]"


class Boot:
    """A statistic's point value and its bootstrap replicates; differences and minima act on both."""

    def __init__(self, point, boot):
        self.point, self.boot = float(point), np.asarray(boot, dtype=np.float64)

    def __sub__(self, other: Boot) -> Boot:
        return Boot(self.point - other.point, self.boot - other.boot)

    def est(self) -> Est:
        ok = self.boot[np.isfinite(self.boot)]
        lo, hi = percentile_interval(ok, LEVEL) if ok.size else (np.nan, np.nan)
        return Est(self.point, float(lo), float(hi))


def least(*stats: Boot) -> Boot:
    """The smallest of several statistics, replicate by replicate."""
    return Boot(min(s.point for s in stats), np.min([s.boot for s in stats], axis=0))


def most(*stats: Boot) -> Boot:
    """The largest of several statistics, replicate by replicate."""
    return Boot(max(s.point for s in stats), np.max([s.boot for s in stats], axis=0))


def gain_pct(mine: Boot, closest: Boot) -> Boot:
    """Percent by which ``mine`` is below ``closest``."""
    return Boot(100 * (1 - mine.point / closest.point), 100 * (1 - mine.boot / closest.boot))


# ---- the evidence: every input, read and checked once ------------------------------------------------------

class Evidence:
    """The results the claims are judged on, with the bootstrap resamples that make their intervals."""

    def __init__(self, cfg, errors: dict, ablation_errors, probes, plan_episodes, params, train_data, test_data):
        from flowmo.evaluate import CONTEXTS, read_errors

        self.cfg, n_boot, seed = cfg, int(cfg["eval"]["bootstrap"]), cfg["seed"]
        self.errors = {m: read_errors(errors[m], [m]) for m in MODELS}
        self.context = read_errors(ablation_errors, CONTEXTS)
        episodes = self.errors["flowmo"]["episode"]
        for name, arrays in (*self.errors.items(), ("ablation", self.context)):
            if not np.array_equal(arrays["episode"], episodes):
                raise FigureError(f"per-window errors of {name} are not on the same windows as FlowMo-WM's")
        self.horizon = self.errors["flowmo"]["flowmo/position"].shape[1]
        self.windows = episode_resamples(episodes, n_boot, seed, ("claims", "prediction"))
        self.probes = {(r["model"], r["features"], r["target"]): Est(float(r["r2"]), float(r["lo"]), float(r["hi"]))
                       for r in read_csv(probes, ("model", "features", "target", "r2", "lo", "hi"))}
        self.params = {r["model"]: (int(r["params"]), int(r["paper_params"]))
                       for r in read_csv(params, ("model", "params", "paper_params"))}
        self.manifests = {s: json.loads((Path(d) / "manifest.json").read_text())
                          for s, d in (("train", train_data), ("test", test_data))}
        self._read_plan(plan_episodes, n_boot, seed)

    def _read_plan(self, path, n_boot, seed):
        from flowmo.plan.cell import CSV_COLUMNS

        rows = read_csv(path, CSV_COLUMNS)
        self.plan, self.draws, self.cells, self.families = {}, {}, {}, {}
        for b in BOATS:
            by_method = {}
            for r in rows:
                if r["boat"] == b:
                    by_method.setdefault(r["method"], []).append(r)
            missing = [m for m in METHODS if m not in by_method]
            if missing:
                raise FigureError(f"{path}: no {b} episodes of {missing}")
            keys = None
            for m in METHODS:
                got = sorted(by_method[m], key=lambda r: (TASKS.index(r["task"]), FLOW_FAMILIES.index(r["flow"]),
                                                          int(r["episode"])))
                k = [(r["task"], r["flow"], int(r["episode"])) for r in got]
                if keys is None:
                    keys = k
                elif k != keys:
                    raise FigureError(f"{path}: {LABELS[m]} did not meet the same {b} episodes as {LABELS[METHODS[0]]}")
                self.plan[(m, b)] = {"success": np.array([int(r["success"]) for r in got], dtype=np.float64),
                                     **{q: np.array([float(r[q]) for r in got])
                                        for q in ("final_distance", "energy", "steps")}}
            self.cells[b] = np.array([f"{t}/{f}" for t, f, _ in keys])
            family = np.array([f for _, f, _ in keys])
            present = [f for f in FLOW_FAMILIES if (family == f).any()]
            self.families[b] = (family[:, None] == np.array(present)[None, :]).astype(np.float64)
            self.draws[b] = stratified_draws(self.cells[b], n_boot, seed, ("claims", "plan", b))

    # prediction and ablations: mean error at a horizon, over the shared windows
    def _mean(self, x) -> Boot:
        return Boot(x.mean(), boot_episode_mean(x, *self.windows))

    def pred(self, model: str, key: str) -> Boot:
        metric, h = key.split("@")
        col = reported_horizon(int(h), self.horizon) - 1
        return self._mean(self.errors[model][f"{model}/{'position' if metric == 'pos' else 'heading'}"][:, col])

    def ctx(self, context: str, h: int) -> Boot:
        return self._mean(self.context[f"{context}/position"][:, reported_horizon(h, self.horizon) - 1])

    def margin(self, key: str, best: str, among) -> Boot:
        """How far the other models of ``among`` are above ``best`` at ``key``: the closest one's margin."""
        return least(*(self.pred(m, key) for m in among if m != best)) - self.pred(best, key)

    # planning: a method's quantity on one boat, over the shared episodes
    def quantity(self, m: str, b: str, q: str) -> Boot:
        """Success in %, final distance over all episodes, energy and steps over successful episodes."""
        d, w = self.plan[(m, b)], self.draws[b]
        s = d["success"]
        if q == "success_pct":
            return Boot(100 * s.mean(), 100 * (w @ s) / len(s))
        if q == "final_distance":
            return Boot(d[q].mean(), (w @ d[q]) / len(s))
        with np.errstate(invalid="ignore", divide="ignore"):
            return Boot((d[q] * s).sum() / s.sum() if s.any() else np.nan, (w @ (d[q] * s)) / (w @ s))

    def success_both(self, m: str) -> Boot:
        n = sum(len(self.plan[(m, b)]["success"]) for b in BOATS)
        return Boot(100 * sum(self.plan[(m, b)]["success"].sum() for b in BOATS) / n,
                    100 * sum(self.draws[b] @ self.plan[(m, b)]["success"] for b in BOATS) / n)

    def flow_spread(self, m: str, b: str) -> Boot:
        """Max minus min failure % across the flow families (the heatmap row's range)."""
        s, w, one_hot = self.plan[(m, b)]["success"], self.draws[b], self.families[b]
        size = one_hot.sum(axis=0)
        point = 100 * (1 - (s @ one_hot) / size)
        boot = 100 * (1 - (w @ (s[:, None] * one_hot)) / size)
        return Boot(point.max() - point.min(), boot.max(axis=1) - boot.min(axis=1))

    def wilson(self, successes, n) -> Est:
        lo, hi = wilson(successes, n)
        return Est(100 * successes / n, 100 * float(lo), 100 * float(hi))

    def mcnemar(self, a: str, b_: str, boat: str) -> str:
        t = mcnemar(self.plan[(a, boat)]["success"], self.plan[(b_, boat)]["success"])
        return f"{LABELS[a]} vs {LABELS[b_]} ({boat}): {t['a_only']}:{t['b_only']} discordant, p = {t['p']:.2g}"

    def counts(self) -> dict:
        """The protocol counts this run used, from its datasets, config and planning episodes."""
        b0 = self.plan[(METHODS[0], BOATS[0])]["success"]
        cells = self.cells[BOATS[0]]
        tasks = {c.split("/")[0] for c in cells}
        flows = {c.split("/")[1] for c in cells}
        return {**data_counts(self.cfg, self.manifests["train"], self.manifests["test"]),
                "episodes_per_cell": len(b0) // len(set(cells)), "episodes_per_bar": len(b0) // len(tasks),
                "episodes_per_heatmap_cell": len(b0) // len(flows), "episodes_per_boat_and_method": len(b0)}


def data_counts(cfg: dict, train: dict, test: dict) -> dict:
    """The dataset and window counts of a run, from its config and its datasets' manifests (``train``,
    ``test``): what the claims check compares with the paper's and the paper's text prints."""
    from flowmo.windows import valid_times

    H = int(cfg["windows"]["horizon"])
    return {"train_episodes": train["n_episodes"], "train_transitions": train["n_episodes"] * train["steps"],
            "train_states": train["n_episodes"] * (train["steps"] + 1), "test_episodes": test["n_episodes"],
            "test_transitions": test["n_episodes"] * test["steps"],
            "valid_windows": train["n_episodes"] * len(valid_times(train["steps"], H)),
            "window_pool": int(cfg["train"]["pool"]),
            "eval_windows": min(int(cfg["eval"]["windows"]), test["n_episodes"] * len(valid_times(test["steps"], H)))}


# ---- the claims, one row each ------------------------------------------------------------------------------

@dataclass(frozen=True)
class Value:
    """One of the paper's numbers against ours."""

    label: str
    ours: Est
    paper: float
    kind: str

    def band(self) -> tuple[float, float]:
        tol, relative, _ = TOLERANCES[self.kind]
        half = tol * abs(self.paper) if relative else tol
        return self.paper - half, self.paper + half

    def within(self) -> bool:
        lo, hi = self.band()
        return bool(np.isfinite(self.ours.value) and lo - 1e-9 <= self.ours.value <= hi + 1e-9)

    def outside(self) -> bool:
        """Significantly outside the tolerance: the whole interval misses the band."""
        lo, hi = self.band()
        return bool(np.isfinite(self.ours.lo) and (self.ours.hi < lo - 1e-9 or self.ours.lo > hi + 1e-9))


@dataclass(frozen=True)
class Claim:
    id: str
    group: str
    text: str
    source: str
    statistic: str
    protocol: str
    effect: Callable | None = None   # Evidence -> Boot or Est, positive where the claim's direction holds
    values: Callable = lambda ev: []  # Evidence -> [Value]
    note: Callable = lambda ev: ""    # Evidence -> str: what else a reader needs (pairwise tests)


PRED, ABL, PROBES, PLAN = ("results/eval/errors/{model}.npz", "results/eval/errors/ablation.npz",
                           "results/eval/probes.csv", "results/plan/episodes.csv")
PAIRED = "paired bootstrap over test episodes"
PLAN_BOOT = "bootstrap over the shared episodes (stratified by cell, paired across methods)"
QUANTITIES = tuple(q for q, _ in P.TABLE1_QUANTITIES)
_Q_KIND = {"success_pct": "success", "final_distance": "distance", "energy": "energy", "steps": "steps"}
_Q_LABEL = {"success_pct": "success %", "final_distance": "final distance", "energy": "energy", "steps": "steps"}


def _lowest(key: str, text: str, gain: bool) -> Claim:
    def values(ev):
        out = [Value(f"FlowMo-WM {key}", ev.pred("flowmo", key).est(), P.PREDICTION[key], "prediction")]
        closest = least(*(ev.pred(m, key) for m in MODELS[1:]))
        if gain:
            out.append(Value("gain over the closest [%]", gain_pct(ev.pred("flowmo", key), closest).est(),
                             P.GAIN_PCT[key], "prediction"))
        else:
            out.append(Value(f"closest comparison model's {key}", closest.est(), P.CLOSEST[key][1], "prediction"))
        return out

    return Claim(f"lowest_{key.replace('@', '')}", "Prediction", text, PRED,
                 f"{PAIRED}: the closest comparison model's {key} minus FlowMo-WM's", "learned",
                 lambda ev: ev.margin(key, "flowmo", MODELS), values)


def _closest(key: str) -> Claim:
    name, paper = P.CLOSEST[key]
    return Claim(f"closest_{key.replace('@', '')}_{name}", "Prediction",
                 f"{LABELS[name]} is the closest comparison model at {key}", PRED,
                 f"{PAIRED}: the next comparison model's {key} minus {LABELS[name]}'s", "learned",
                 lambda ev: ev.margin(key, name, MODELS[1:]),
                 lambda ev: [Value(f"{LABELS[name]} {key}", ev.pred(name, key).est(), paper, "prediction")])


def _ablation(cid: str, text: str, worse: str, than: str, h: int, value: bool) -> Claim:
    return Claim(cid, "Context ablation", text, ABL, f"{PAIRED}: pos@{h} with {worse} minus with {than} context",
                 "learned", lambda ev: ev.ctx(worse, h) - ev.ctx(than, h),
                 (lambda ev: [Value(f"pos@{h}, {worse} context", ev.ctx(worse, h).est(), P.ABLATION[(worse, h)],
                                    "ablation")]) if value else (lambda ev: []))


def _probe(target: str, decodable: bool) -> Claim:
    def effect(ev):
        r = ev.probes[("flowmo", "z+c", target)]
        return Est(r.value - NEAR_ZERO, r.lo - NEAR_ZERO, r.hi - NEAR_ZERO) if decodable else \
            Est(NEAR_ZERO - r.value, NEAR_ZERO - r.hi, NEAR_ZERO - r.lo)

    name = target.replace("_", " ")
    return Claim(f"{target}_{'decodable' if decodable else 'near_zero'}", "Probes",
                 f"{name} is {'linearly decodable' if decodable else 'near zero (linear R^2 below 0.1)'} "
                 f"from FlowMo-WM's [z, c]", PROBES,
                 f"R^2 {'above' if decodable else 'below'} {NEAR_ZERO} on held-out episodes (bootstrap over them)",
                 "learned", effect,
                 (lambda ev: [Value("R^2", ev.probes[("flowmo", "z+c", target)], P.PROBE_MOMENTUM_R2, "r2")])
                 if decodable else (lambda ev: []))


def _best_learned() -> Claim:
    """FlowMo-WM the best learned planner over both boats (per boat: Table 1's bold success marks)."""
    def values(ev):
        out = []
        for m in MODELS:
            k = int(sum(ev.plan[(m, b)]["success"].sum() for b in BOATS))
            n = sum(len(ev.plan[(m, b)]["success"]) for b in BOATS)
            out.append(Value(f"{LABELS[m]} success % (both boats)", ev.wilson(k, n), P.PLAN_SUCCESS_PCT[m],
                             "success"))
        return out

    return Claim("best_learned_planner_both", "Planning",
                 "FlowMo-WM has the highest success among learned planners (both boats)", PLAN,
                 f"{PLAN_BOOT}: FlowMo-WM's success minus the best other learned planner's, in points", "planning",
                 lambda ev: ev.success_both("flowmo") - most(*(ev.success_both(m) for m in MODELS[1:])), values,
                 lambda ev: "; ".join(ev.mcnemar("flowmo", m, b) for b in BOATS for m in MODELS[1:]))


def _flow_sensitive(m: str) -> Claim:
    return Claim(f"flow_sensitive_{m}", "Planning",
                 f"the twin boat is more flow-sensitive than the triangle under {LABELS[m]} (\"consistently\")",
                 PLAN, f"{PLAN_BOOT}: twin minus triangle range (max - min) of failure % across flow families",
                 "planning" if m in MODELS else "los",
                 lambda ev: ev.flow_spread(m, "twin") - ev.flow_spread(m, "triangle"),
                 note=lambda ev: "ranges: " + ", ".join(f"{b} {ev.flow_spread(m, b).est().text('{:.1f}')}"
                                                         for b in BOATS))


def _table1(m: str, b: str, q: str) -> Claim:
    def value(ev):
        if q == "success_pct":
            s = ev.plan[(m, b)]["success"]
            ours = ev.wilson(int(s.sum()), len(s))
        else:
            ours = ev.quantity(m, b, q).est()
        return [Value(f"{LABELS[m]}, {b}, {_Q_LABEL[q]}", ours, P.TABLE1[(m, b)][QUANTITIES.index(q)], _Q_KIND[q])]

    return Claim(f"table1_{m}_{b}_{q}", "Table 1", f"Table 1: {LABELS[m]}, {b}, {_Q_LABEL[q]}", PLAN,
                 "Wilson interval" if q == "success_pct" else f"{PLAN_BOOT} of the mean",
                 "planning" if m in MODELS else "los", values=value)


def _bold(block: tuple, b: str, q: str, better: str) -> Claim | None:
    """Table 1's bold entry of one block and column: the paper's best there beats the block's others."""
    col = QUANTITIES.index(q)
    paper = {m: P.TABLE1[(m, b)][col] for m in block}
    best = (max if better == "higher" else min)(paper.values())
    bold = [m for m in block if paper[m] == best]
    if len(bold) != 1:
        return None  # a tie in the paper (the triangle LOS successes): no order to check, only the entries
    top = bold[0]
    sign = 1 if better == "higher" else -1

    def effect(ev):
        mine, others = ev.quantity(top, b, q), [ev.quantity(m, b, q) for m in block if m != top]
        gaps = [Boot(sign * (mine.point - o.point), sign * (mine.boot - o.boot)) for o in others]
        return least(*gaps)

    kind = "learned" if block == MODELS else "LOS"
    others = [m for m in block if m != top]
    return Claim(f"bold_{'learned' if block == MODELS else 'los'}_{b}_{q}", "Table 1",
                 f"Table 1 bold: {LABELS[top]} has the {'highest' if sign > 0 else 'lowest'} {_Q_LABEL[q]} of the "
                 f"{kind} block ({b})", PLAN, f"{PLAN_BOOT}: {LABELS[top]}'s margin over the block's next best",
                 "planning" if block == MODELS else "los", effect,
                 note=(lambda ev: "; ".join(ev.mcnemar(top, m, b) for m in others)) if q == "success_pct"
                 else (lambda ev: ""))


def _triangle_easier(ev) -> Boot:
    return least(*(ev.quantity(m, "triangle", "success_pct") - ev.quantity(m, "twin", "success_pct")
                   for m in MODELS))


def claims() -> list[Claim]:
    """Every claim of the paper, one row each."""
    rows = [
        _lowest("pos@20", "FlowMo-WM has the lowest pos@20 of the four models, about 32 % below the closest", True),
        _lowest("pos@60", "FlowMo-WM has the lowest pos@60 of the four models, about 19 % below the closest", True),
        _lowest("heading@60", "the secondary heading metric follows the same trend: FlowMo-WM's heading@60 is "
                              "the lowest", False),
        _closest("pos@20"), _closest("pos@60"),
        _ablation("zero_raises_pos20", "zeroing the context raises pos@20", "zero", "inferred", 20, True),
        _ablation("zero_raises_pos60", "zeroing the context raises pos@60", "zero", "inferred", 60, True),
        _ablation("shuffled_raises_pos20", "shuffling the context raises pos@20", "shuffled", "inferred", 20, False),
        _ablation("shuffled_raises_pos60", "shuffling the context raises pos@60", "shuffled", "inferred", 60, False),
        _ablation("shuffled_worst_pos20", "shuffled context raises pos@20 further than zero context", "shuffled",
                  "zero", 20, True),
        _ablation("shuffled_worst_pos60", "shuffled context raises pos@60 further than zero context", "shuffled",
                  "zero", 60, True),
        _probe("momentum", True), _probe("local_flow", False), _probe("drift", False),
        _best_learned(),
        Claim("learned_better_on_triangle", "Planning",
              "every learned planner succeeds more often on the triangle than on the twin", PLAN,
              f"{PLAN_BOOT}: the smallest triangle-minus-twin success difference over the four, in points",
              "planning", _triangle_easier),
        *(_flow_sensitive(m) for m in METHODS),
        Claim("params_matched", "Protocol", "the four models' parameter counts are the paper's (closely matched)",
              "results/tables/params.csv", "counted from the built models", "params",
              values=lambda ev: [Value(f"{LABELS[m]} parameters", Est(*(ev.params[m][0],) * 3), ev.params[m][1],
                                       "params") for m in MODELS]),
        Claim("protocol_counts", "Protocol", "the dataset, window and episode counts are the paper's",
              "results/data/*/manifest.json, results/plan/episodes.csv", "counted from the run's data", "counts",
              values=lambda ev: [Value(k.replace("_", " "), Est(*(float(v),) * 3), P.COUNTS[k], "count")
                                 for k, v in ev.counts().items()]),
    ]
    rows += [_table1(m, b, q) for m in METHODS for b in BOATS for q, _ in P.TABLE1_QUANTITIES]
    rows += [c for block in (MODELS, LOS_METHODS) for b in BOATS for q, better in P.TABLE1_QUANTITIES
             if (c := _bold(block, b, q, better)) is not None]
    return rows


# ---- verdicts ----------------------------------------------------------------------------------------------

def _get(cfg: dict, path: str):
    node = cfg
    for k in path.split("."):
        node = node[k]
    return node


def comparable(cfg: dict, paper_cfg: dict, protocol: str) -> bool:
    """Whether the run's config is the paper profile's on every path of ``protocol``."""
    return all(_get(cfg, p) == _get(paper_cfg, p) for p in PROTOCOLS[protocol])


def profile_name(cfg: dict) -> str:
    paths = sorted({p for ps in PROTOCOLS.values() for p in ps})
    for name, files in PROFILES.items():
        ref = load([REPO_ROOT / f for f in files])
        if all(_get(cfg, p) == _get(ref, p) for p in paths):
            return name
    return "custom"


def verdict(effect: Est | None, values: list[Value], is_comparable: bool) -> str:
    if effect is not None:
        if effect.hi < 0:
            return "contradicted"
        if not effect.lo > 0:
            return "inconclusive"
        return "reproduced" if is_comparable and all(v.within() for v in values) else "direction"
    if not is_comparable:
        return "not comparable"
    if all(v.within() for v in values):
        return "reproduced"
    return "contradicted" if any(v.outside() for v in values) else "inconclusive"


def judge(ev: Evidence, paper_cfg: dict) -> list[dict]:
    """Every claim with its effect, values and verdict."""
    out = []
    for c in claims():
        eff = c.effect(ev) if c.effect is not None else None
        eff = eff.est() if isinstance(eff, Boot) else eff
        values = c.values(ev)
        ok = comparable(ev.cfg, paper_cfg, c.protocol)
        out.append({"claim": c, "effect": eff, "values": values, "comparable": ok,
                    "verdict": verdict(eff, values, ok), "note": c.note(ev)})
    return out


def _fmt(x: float) -> str:
    """A paper value or tolerance bound: thousands separated, else four significant digits."""
    return f"{x:,.0f}" if abs(x) >= 1000 else f"{x:.4g}"


def value_text(v: Value, is_comparable: bool) -> str:
    lo, hi = v.band()
    tol = "exact" if v.kind == "count" else f"[{_fmt(lo)}, {_fmt(hi)}]"
    mark = ("within" if v.within() else "outside") if is_comparable else "not comparable at this profile"
    fmt = "{:,.0f}" if v.kind in ("count", "params") else ("{:.1f}" if v.kind in ("success", "energy", "steps")
                                                            else "{:.3f}")
    return f"{v.label}: {v.ours.text(fmt)} vs paper {_fmt(v.paper)} (tolerance {tol}: {mark})"


def tally(rows, profile: str) -> list[str]:
    """The two summary lines (the text's claims; Table 1's entries and bold marks) from rows that carry a
    ``group``, a ``verdict`` and ``comparable`` (judged claims or ``claims.csv``'s rows)."""
    lines = []
    for title, part in (("Claims", [r for r in rows if r["group"] != "Table 1"]),
                        ("Table 1 entries and bold marks", [r for r in rows if r["group"] == "Table 1"])):
        counts = {v: sum(r["verdict"] == v for r in part) for v in VERDICTS}
        parts = ", ".join(f"{n} {v}" for v, n in counts.items() if n)
        n_nc = sum(r["comparable"] in (False, "no") for r in part)
        tail = f"; values not comparable at this profile for {n_nc}" if n_nc else ""
        lines.append(f"{title} (profile: {profile}): {parts}, of {len(part)}{tail}")
    return lines


def summary_lines(judged: list[dict], profile: str) -> list[str]:
    return tally([{"group": j["claim"].group, "verdict": j["verdict"], "comparable": j["comparable"]}
                  for j in judged], profile)


COLUMNS = ("id", "group", "verdict", "claim", "effect", "effect_lo", "effect_hi", "comparable", "values", "note",
           "statistic", "source")


def write_claims(csv, md, cfg, prediction_flowmo, prediction_lewm, prediction_rssm, prediction_tdmpc2,
                 ablation_errors, probes, plan_episodes, params, train_data, test_data) -> str:
    """Judge every claim on this run's results; write ``csv`` and ``md`` (grouped by verdict) and return the
    summary lines."""
    errors = {"flowmo": prediction_flowmo, "lewm": prediction_lewm, "rssm": prediction_rssm,
              "tdmpc2": prediction_tdmpc2}
    ev = Evidence(cfg, errors, ablation_errors, probes, plan_episodes, params, train_data, test_data)
    judged = judge(ev, load([REPO_ROOT / f for f in PROFILES["paper"]]))
    profile = profile_name(cfg)
    rows = []
    for j in judged:
        c, e = j["claim"], j["effect"]
        rows.append([c.id, c.group, j["verdict"], c.text, *(("", "", "") if e is None else
                                                           (f"{e.value:.6g}", f"{e.lo:.6g}", f"{e.hi:.6g}")),
                     "yes" if j["comparable"] else "no", "; ".join(value_text(v, j["comparable"]) for v in j["values"]),
                     j["note"], c.statistic, c.source])
    write_csv(csv, COLUMNS, rows)
    lines = summary_lines(judged, profile)
    out = [f"# {lines[0]}", "", f"**{lines[1]}**", "",
           "Verdicts (`flowmo.figures.claims`, paper/PROTOCOL.md): *reproduced*: the claim's direction is "
           "significant at 95 % and its values are within tolerance of the paper's; *direction*: significant, "
           "values outside tolerance or not comparable at this profile; *inconclusive*: the interval spans no "
           "effect; *contradicted*: significant the other way; *not comparable*: a value whose protocol is not "
           "the paper's at this profile. Effect: positive where the paper's direction holds, with its 95 % "
           "interval.", ""]
    for section, keep in (("Claims", lambda j: j["claim"].group != "Table 1"),
                          ("Table 1, entry by entry, and its bold marks", lambda j: j["claim"].group == "Table 1")):
        out += [f"## {section}", ""]
        for v in VERDICTS:
            group = [j for j in judged if keep(j) and j["verdict"] == v]
            if not group:
                continue
            out += [f"### {v} ({len(group)})", "", "| claim | effect [95 % CI] | values | statistic | source |",
                    "|---|---|---|---|---|"]
            for j in group:
                c = j["claim"]
                eff = "" if j["effect"] is None else j["effect"].text("{:.3g}")
                vals = "<br>".join(value_text(x, j["comparable"]) for x in j["values"])
                if j["note"]:
                    vals = f"{vals}<br>{j['note']}" if vals else j["note"]
                out.append(f"| {c.text} | {eff} | {vals} | {c.statistic} | `{c.source}` |")
            out.append("")
    atomic_write_text(md, "\n".join(out))
    return "\n".join(lines)
