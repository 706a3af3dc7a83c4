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
* **direction, magnitude not reproduced**: the effect is significant and the run's protocol is the paper's,
  but a value lies *far* outside its tolerance: its whole interval misses the band of ``far`` times the
  tolerance (``TOLERANCES``). The summary lines count it apart from both *reproduced* and *direction*;
* **inconclusive**: the effect's interval spans zero;
* **contradicted**: the interval lies below zero: significant the other way.

A claim whose direction is decided by a permutation test (the flow sensitivity: ``Claim.test``) reads the
test's one-sided p values in place of the interval: significant where the one in the paper's direction is
below 2.5 %, contradicted where the other one is. A claim with a *positive control* (the probes' "not
decodable": ``Claim.control``) is inconclusive wherever its control fails, whatever its effect.

Each row also reports its *magnitude*: *within* (every value within tolerance), *outside*, *far outside*, or
*not comparable* (the protocol is not the paper's; empty for a claim without values).

A claim without a direction (a Table 1 entry, a count, a parameter count) is a value alone: reproduced within
tolerance; contradicted where its whole interval lies outside the tolerance band; inconclusive otherwise; and
*not comparable* where the run's protocol for it is not the paper's.

Intervals: a paired bootstrap over test episodes for prediction and ablations (every model and context meets
the same windows: one resample serves all), the probes' own bootstrap over held-out episodes, and for planning
a bootstrap over the shared episodes, stratified by cell and paired across methods (every method meets the
same episodes), with exact McNemar tests for each pair the paper ranks and Wilson intervals on success rates.
``eval.bootstrap`` resamples, seeded from the master seed. With several training seeds (``train.seeds``) each
bootstrap is two-level: seeds, then episodes within a seed (``Evidence``).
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
from flowmo.seeding import for_train_seed, rng_for
from flowmo.stats import (
    boat_dispersion_test,
    boot_episode_mean,
    episode_resamples,
    family_effect_test,
    family_variance,
    mcnemar,
    percentile_interval,
    seed_draws,
    stratified_draws,
    two_level,
    wilson,
)

#: Tolerance of each kind of value: (tolerance, relative?, far, why). ``far``: how many tolerances away a value
#: must lie, its whole interval beyond them, for its magnitude to be "far outside" (a significant effect then
#: reads "direction, magnitude not reproduced" at a comparable profile); the reason for each follows its ";".
TOLERANCES = {
    "prediction": (0.25, True, 2.0, "errors of a retrained model vary with seed and hardware; a quarter keeps the "
                                    "paper's ordering gaps (15-30 %) distinguishable; far at half the paper's "
                                    "value: twice what seed and hardware were seen to move an error (one commit "
                                    "on two machines: pos@60 1.165 and 1.274 m, 9 %)"),
    "ablation": (0.25, True, 2.0, "as for prediction: the same model's errors under another context; far as for "
                                  "prediction"),
    "r2": (0.15, False, 2.0, "R^2 is bounded and compared absolutely; 0.15 separates 'substantial' from 'near "
                             "zero'; far at 0.3: a probe that far from the paper's R^2 decodes a different share "
                             "of the target, not the same share with noise"),
    "success": (5.0, False, 3.0, "points: about twice the 95 % Wilson half-width at the paper's 2,000 episodes; "
                                 "far at 15 points: beyond what the planner's sampling moved a method's success "
                                 "at a fixed budget (the ceiling runs, PROTOCOL 16)"),
    "distance": (0.25, True, 2.0, "final distance mixes near-goal and failed episodes, so it moves more than "
                                  "success; far at half the paper's value"),
    "energy": (0.30, True, 2.0, "energy is sum ||a||^2, quadratic in the commands: the noisiest of the four "
                                "columns; far at 60 % of the paper's value"),
    "steps": (0.20, True, 2.0, "steps to success are bounded by the step limit and vary less than energy; far at "
                               "40 %"),
    "params": (0.001, True, 10.0, "the architectures are specified: counts must agree to 0.1 %; far at 1 %: a "
                                  "different architecture, not a rounding"),
    "count": (0.0, False, 1.0, "protocol counts are exact; any difference is far"),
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
#: A "not decodable" probe is informative only where the same features decode momentum: the momentum probe's
#: R^2 interval must lie above this floor, the same line that calls a flow probe near zero, so that the two
#: intervals sit on either side of it (else an untrained model, which decodes nothing, would pass).
POSITIVE_CONTROL = NEAR_ZERO
ALPHA = 0.025  # one-sided level of a permutation test's verdict: two-sided 5 %, as the 95 % intervals
MAGNITUDE_FAR = "direction, magnitude not reproduced"
VERDICTS = ("reproduced", "direction", MAGNITUDE_FAR, "inconclusive", "contradicted", "not comparable")
#: What "comparable" means: the run's config equals ``config/paper.yaml`` on a claim's paths: the paper's
#: protocol as this artifact implements it, which makes these choices in every profile (paper/PROTOCOL.md).
ARTIFACT_CHOICES = (
    ("GroupNorm after each encoder convolution", 9),
    ("positions standardized in the loss by 2.887 m", 10),
    ("the hull drawn with a red heading mark", 7),
    ("iCEM-style sampling: coloured noise and elites carried between rounds", 16),
    ("station keeping held for 30 steps", 12),
)


def choices_sentence() -> str:
    """One sentence: what "comparable" means, and the artifact's own choices in every profile."""
    listed = "; ".join(f"{c} (PROTOCOL {n})" for c, n in ARTIFACT_CHOICES)
    return ("Comparable means the paper's protocol as this artifact implements it (config/paper.yaml), not the "
            f"paper's exact protocol: every profile makes these choices of its own: {listed}.")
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
    """The results the claims are judged on, with the bootstrap resamples that make their intervals.

    With several training seeds (``replicates``: {seed: {"errors": {model: file}, "ablation_errors": file,
    "plan_episodes": file}} beside seed 0's files) every statistic is computed on each seed's run and combined
    by the two-level bootstrap (``flowmo.stats.two_level``): resampled seeds, then each drawn seed's own
    episode resample. Rates, the flow-sensitivity tests and McNemar's tests pool the seeds' episodes (cells and
    tasks told apart by seed). With seed 0 alone every number is the one-seed run's, unchanged.
    """

    def __init__(self, cfg, errors: dict, ablation_errors, probes, plan_episodes, params, train_data, test_data,
                 flow_strength, replicates: dict | None = None):
        self.cfg, n_boot, seed = cfg, int(cfg["eval"]["bootstrap"]), cfg["seed"]
        sources = {0: {"errors": errors, "ablation_errors": ablation_errors, "plan_episodes": plan_episodes},
                   **dict(sorted((replicates or {}).items()))}
        self.seeds = list(sources)
        self.runs = [self._read_run(s, src, n_boot, seed) for s, src in sources.items()]
        self.seed_counts = seed_draws(len(self.runs), n_boot, seed, "claims") if len(self.runs) > 1 else None
        self.horizon = self.runs[0]["errors"]["flowmo"]["flowmo/position"].shape[1]
        self.probes = {(r["model"], r["features"], r["target"]): Est(float(r["r2"]), float(r["lo"]), float(r["hi"]))
                       for r in read_csv(probes, ("model", "features", "target", "r2", "lo", "hi"))}
        self.params = {r["model"]: (int(r["params"]), int(r["paper_params"]))
                       for r in read_csv(params, ("model", "params", "paper_params"))}
        self.manifests = {s: json.loads((Path(d) / "manifest.json").read_text())
                          for s, d in (("train", train_data), ("test", test_data))}
        self._pool_plan()
        self._read_strength(flow_strength)

    def _read_run(self, train_seed: int, src: dict, n_boot: int, seed: int) -> dict:
        """One training seed's per-window errors, ablation errors and planning episodes, with its own resamples."""
        from flowmo.evaluate import CONTEXTS, read_errors

        where = f" (training seed {train_seed})" if train_seed else ""
        missing = [m for m in MODELS if m not in src["errors"]]
        if missing:
            raise FigureError(f"no per-window errors of {missing}{where}")
        run = {"seed": train_seed, "errors": {m: read_errors(src["errors"][m], [m]) for m in MODELS},
               "context": read_errors(src["ablation_errors"], CONTEXTS)}
        episodes = run["errors"]["flowmo"]["episode"]
        for name, arrays in (*run["errors"].items(), ("ablation", run["context"])):
            if not np.array_equal(arrays["episode"], episodes):
                raise FigureError(f"per-window errors of {name}{where} are not on the same windows as FlowMo-WM's")
        if train_seed and not np.array_equal(episodes, self._episodes):
            raise FigureError(f"per-window errors{where} are not on seed 0's windows")
        self._episodes = episodes
        run["windows"] = episode_resamples(episodes, n_boot, seed, for_train_seed(train_seed, "claims", "prediction"))
        run.update(self._read_plan(src["plan_episodes"], n_boot, seed, train_seed))
        return run

    def _read_strength(self, path):
        """Each grid episode's flow strength (``results/plan/flow_strength.csv``), in one seed's grid order per
        boat (every seed meets the same grid)."""
        from flowmo.plan.calibration import STRENGTH_COLUMNS

        got = {(r["boat"], r["task"], r["flow"], int(r["episode"])): float(r["strength"])
               for r in read_csv(path, STRENGTH_COLUMNS)}
        self.strength = {}
        for b in BOATS:
            keys = self.runs[0]["grid"][b]
            missing = [k for k in keys if (b, *k) not in got]
            if missing:
                raise FigureError(f"{path}: no flow strength for {len(missing)} {b} episodes of the grid, e.g. "
                                  f"{missing[0]}")
            self.strength[b] = np.array([got[(b, *k)] for k in keys])

    @staticmethod
    def _read_plan(path, n_boot, seed, train_seed=0) -> dict:
        """One seed's planning episodes: {"plan": {(method, boat): arrays}, "grid": {boat: [(task, family,
        episode)]}, "draws": {boat: its stratified resamples}}."""
        from flowmo.plan.cell import CSV_COLUMNS

        rows = read_csv(path, CSV_COLUMNS)
        out = {"plan": {}, "grid": {}, "draws": {}}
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
                out["plan"][(m, b)] = {"success": np.array([int(r["success"]) for r in got], dtype=np.float64),
                                       **{q: np.array([float(r[q]) for r in got])
                                          for q in ("final_distance", "energy", "steps")}}
            out["grid"][b] = keys
            cells = np.array([f"{t}/{f}" for t, f, _ in keys])
            out["draws"][b] = stratified_draws(cells, n_boot, seed, for_train_seed(train_seed, "claims", "plan", b))
        return out

    def _pool_plan(self):
        """Every seed's planning episodes one after another: ``plan``, ``grid``, ``cells``, ``family_of``,
        ``task_of`` (a cell and a task told apart by seed where there are several)."""
        self.plan, self.grid, self.cells, self.family_of, self.task_of = {}, {}, {}, {}, {}
        self._flow_tests = {}
        several = len(self.runs) > 1
        for b in BOATS:
            for r in self.runs[1:]:
                if r["grid"][b] != self.runs[0]["grid"][b]:
                    raise FigureError(f"training seed {r['seed']}'s {b} planning episodes are not seed 0's")
            self.grid[b] = [k for r in self.runs for k in r["grid"][b]]
            tag = [f"{r['seed']}/" if several else "" for r in self.runs for _ in r["grid"][b]]
            self.cells[b] = np.array([f"{g}{t}/{f}" for g, (t, f, _) in zip(tag, self.grid[b])])
            self.task_of[b] = np.array([f"{g}{t}" for g, (t, _, _) in zip(tag, self.grid[b])])
            self.family_of[b] = np.array([f for _, f, _ in self.grid[b]])
        for key in self.runs[0]["plan"]:
            self.plan[key] = {q: np.concatenate([r["plan"][key][q] for r in self.runs])
                              for q in self.runs[0]["plan"][key]}

    def _across(self, per_run: Callable[[dict], Boot]) -> Boot:
        """A statistic over the training seeds (``two_level``): the one seed's own where there is one."""
        stats = [per_run(r) for r in self.runs]
        return Boot(*two_level([x.point for x in stats], [x.boot for x in stats], self.seed_counts))

    # prediction and ablations: mean error at a horizon, over the shared windows
    @staticmethod
    def _mean(run, x) -> Boot:
        return Boot(x.mean(), boot_episode_mean(x, *run["windows"]))

    def pred(self, model: str, key: str) -> Boot:
        metric, h = key.split("@")
        col = reported_horizon(int(h), self.horizon) - 1
        name = f"{model}/{'position' if metric == 'pos' else 'heading'}"
        return self._across(lambda r: self._mean(r, r["errors"][model][name][:, col]))

    def pred_over_horizon(self, model: str, metric: str) -> Boot:
        """A model's error averaged over the whole horizon h = 1..H (``metric``: position or heading)."""
        return self._across(lambda r: self._mean(r, r["errors"][model][f"{model}/{metric}"].mean(axis=1)))

    def ctx(self, context: str, h: int) -> Boot:
        col = reported_horizon(h, self.horizon) - 1
        return self._across(lambda r: self._mean(r, r["context"][f"{context}/position"][:, col]))

    def margin(self, key: str, best: str, among) -> Boot:
        """How far the other models of ``among`` are above ``best`` at ``key``: the closest one's margin."""
        return least(*(self.pred(m, key) for m in among if m != best)) - self.pred(best, key)

    # planning: a method's quantity on one boat, over the shared episodes
    def quantity(self, m: str, b: str, q: str) -> Boot:
        """Success in %, final distance over all episodes, energy and steps over successful episodes."""
        return self._across(lambda r: self._quantity(r, m, b, q))

    @staticmethod
    def _quantity(run, m: str, b: str, q: str) -> Boot:
        d, w = run["plan"][(m, b)], run["draws"][b]
        s = d["success"]
        if q == "success_pct":
            return Boot(100 * s.mean(), 100 * (w @ s) / len(s))
        if q == "final_distance":
            return Boot(d[q].mean(), (w @ d[q]) / len(s))
        with np.errstate(invalid="ignore", divide="ignore"):
            return Boot((d[q] * s).sum() / s.sum() if s.any() else np.nan, (w @ (d[q] * s)) / (w @ s))

    def success_both(self, m: str) -> Boot:
        def one(r):
            n = sum(len(r["plan"][(m, b)]["success"]) for b in BOATS)
            return Boot(100 * sum(r["plan"][(m, b)]["success"].sum() for b in BOATS) / n,
                        100 * sum(r["draws"][b] @ r["plan"][(m, b)]["success"] for b in BOATS) / n)
        return self._across(one)

    def success_rate(self, m: str, boats=BOATS) -> Est:
        """Success % of ``m`` over ``boats``' episodes: its Wilson interval with one seed; with several, the
        two-level bootstrap (a Wilson interval on the pooled episodes would ignore the seeds' spread)."""
        if len(self.runs) > 1:
            return (self.quantity(m, boats[0], "success_pct") if len(boats) == 1 else self.success_both(m)).est()
        k = int(sum(self.plan[(m, b)]["success"].sum() for b in boats))
        return self.wilson(k, sum(len(self.plan[(m, b)]["success"]) for b in boats))

    def flow_spread(self, m: str, b: str) -> Boot:
        """Max minus min failure % across the flow families (the heatmap row's range)."""
        def one(r):
            s, w, one_hot = r["plan"][(m, b)]["success"], r["draws"][b], self._families(r, b)
            size = one_hot.sum(axis=0)
            point = 100 * (1 - (s @ one_hot) / size)
            boot = 100 * (1 - (w @ (s[:, None] * one_hot)) / size)
            return Boot(point.max() - point.min(), boot.max(axis=1) - boot.min(axis=1))
        return self._across(one)

    @staticmethod
    def _families(run, b) -> np.ndarray:
        family = np.array([f for _, f, _ in run["grid"][b]])
        present = [f for f in FLOW_FAMILIES if (family == f).any()]
        return (family[:, None] == np.array(present)[None, :]).astype(np.float64)

    def flow_variance(self, m: str, b: str) -> Boot:
        """The between-family variance of success in points^2, binomial noise removed (``family_variance``),
        with its bootstrap over the boat's episodes (stratified by cell). The replicates are shifted by their
        bias: resampled within a cell, an episode repeats, so a replicate's noise term averages (n - 1) / n of
        the estimate's and the replicates centre on the uncorrected variance instead of the estimate."""
        def one(r):
            s, keys = r["plan"][(m, b)]["success"], r["grid"][b]
            family, cells = np.array([f for _, f, _ in keys]), np.array([f"{t}/{f}" for t, f, _ in keys])
            point = 1e4 * family_variance(s, family, cells)
            boot = 1e4 * family_variance(s, family, cells, r["draws"][b])
            return Boot(point, boot - (boot.mean() - point))
        return self._across(one)

    def flow_tests(self, m: str) -> dict:
        """The flow-sensitivity tests of method ``m``: twin against triangle (``boat_dispersion_test``) and each
        boat's family effect (``family_effect_test``), as many permutations as bootstrap resamples, on every
        seed's episodes (permuted within a seed's cells and tasks)."""
        if m not in self._flow_tests:
            if self.grid["twin"] != self.grid["triangle"]:
                raise FigureError("the twin and the triangle did not meet the same grid of tasks, families and "
                                  "episodes: their flow sensitivity cannot be compared")
            n, seed = int(self.cfg["eval"]["bootstrap"]), self.cfg["seed"]
            family, cells, task = self.family_of["twin"], self.cells["twin"], self.task_of["twin"]
            out = {"boats": boat_dispersion_test(self.plan[(m, "twin")]["success"],
                                                 self.plan[(m, "triangle")]["success"], family, cells, n,
                                                 rng_for(seed, "permutation", "claims", "flow_sensitivity", m))}
            for b in BOATS:
                out[b] = family_effect_test(self.plan[(m, b)]["success"], family, task, n,
                                            rng_for(seed, "permutation", "claims", "family_effect", m, b))
            self._flow_tests[m] = out
        return self._flow_tests[m]

    def strength_slope(self, m: str, boats=BOATS) -> Boot:
        """Failure's least-squares slope against flow strength, in points per 0.1 of strength, over the
        episodes of ``boats`` (each boat's strength relative to its own authority), with the bootstrap over
        the shared episodes (stratified by cell, each boat's own draws). NaN where the strength does not vary."""
        x = np.concatenate([self.strength[b] for b in boats])

        def slope(weights, y):
            n = weights.sum(axis=-1)
            mx, my = weights @ x / n, weights @ y / n
            var = weights @ (x * x) / n - mx * mx
            with np.errstate(invalid="ignore", divide="ignore"):
                return 0.1 * (weights @ (x * y) / n - mx * my) / np.where(var > 1e-15, var, np.nan)

        def one(r):
            y = np.concatenate([100 * (1 - r["plan"][(m, b)]["success"]) for b in boats])
            w = np.concatenate([r["draws"][b] for b in boats], axis=1)
            return Boot(slope(np.ones_like(x), y), slope(w, y))

        return self._across(one)

    def wilson(self, successes, n) -> Est:
        lo, hi = wilson(successes, n)
        return Est(100 * successes / n, 100 * float(lo), 100 * float(hi))

    def mcnemar(self, a: str, b_: str, boat: str) -> str:
        t = mcnemar(self.plan[(a, boat)]["success"], self.plan[(b_, boat)]["success"])
        return f"{LABELS[a]} vs {LABELS[b_]} ({boat}): {t['a_only']}:{t['b_only']} discordant, p = {t['p']:.2g}"

    def counts(self) -> dict:
        """The protocol counts this run used, from its datasets, config and planning episodes."""
        b0 = self.runs[0]["plan"][(METHODS[0], BOATS[0])]["success"]
        cells = np.array([f"{t}/{f}" for t, f, _ in self.runs[0]["grid"][BOATS[0]]])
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

    def band(self, times: float = 1.0) -> tuple[float, float]:
        """The tolerance band around the paper's value (``times`` tolerances wide on each side)."""
        tol, relative, _, _ = TOLERANCES[self.kind]
        half = times * (tol * abs(self.paper) if relative else tol)
        return self.paper - half, self.paper + half

    def within(self) -> bool:
        lo, hi = self.band()
        return bool(np.isfinite(self.ours.value) and lo - 1e-9 <= self.ours.value <= hi + 1e-9)

    def outside(self, times: float = 1.0) -> bool:
        """Significantly outside the tolerance: the whole interval misses the band (``times`` tolerances)."""
        lo, hi = self.band(times)
        return bool(np.isfinite(self.ours.lo) and (self.ours.hi < lo - 1e-9 or self.ours.lo > hi + 1e-9))

    def far(self) -> bool:
        """Far outside: the whole interval misses the band of ``far`` tolerances (any miss, for exact kinds)."""
        tol, _, times, _ = TOLERANCES[self.kind]
        return self.outside(times) if tol > 0 else not self.within()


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
    test: Callable | None = None     # Evidence -> (p in the claim's direction, p against it): decides in place
    #                                  of the effect's interval (a permutation test)
    control: Callable | None = None  # Evidence -> (held?, why): a positive control the verdict needs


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


def _heading_trend() -> Claim:
    """The heading metric's trend beyond h = 60: FlowMo-WM lowest at h = 20 as at h = 60, and over the horizon."""
    def effect(ev):
        over = least(*(ev.pred_over_horizon(m, "heading") for m in MODELS[1:])) - ev.pred_over_horizon("flowmo",
                                                                                                          "heading")
        return least(ev.margin("heading@20", "flowmo", MODELS), over)

    return Claim("heading_trend_whole_horizon", "Prediction",
                 "the heading metric follows the position trend over the horizon: FlowMo-WM's heading error is the "
                 "lowest at h = 20 and averaged over h = 1..H", PRED,
                 f"{PAIRED}: the smaller of the closest comparison model's margin at heading@20 and averaged over "
                 "the horizon", "learned", effect)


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


def _momentum_control(features: str) -> Callable:
    """The positive control of a "not decodable" probe: the same features decode momentum (``POSITIVE_CONTROL``)."""
    def control(ev):
        r = ev.probes[("flowmo", features, "momentum")]
        held = bool(r.lo > POSITIVE_CONTROL)
        return held, (f"positive control: momentum R^2 from the same features {r.text()}, "
                      f"{'above' if held else 'not above'} {POSITIVE_CONTROL}")
    return control


def _probe(target: str, decodable: bool, features: str = "z+c") -> Claim:
    def effect(ev):
        r = ev.probes[("flowmo", features, target)]
        return Est(r.value - NEAR_ZERO, r.lo - NEAR_ZERO, r.hi - NEAR_ZERO) if decodable else \
            Est(NEAR_ZERO - r.value, NEAR_ZERO - r.hi, NEAR_ZERO - r.lo)

    name, tag = target.replace("_", " "), "" if features == "z+c" else "_c"
    where = "[z, c]" if features == "z+c" else "context c alone"
    stat = f"R^2 {'above' if decodable else 'below'} {NEAR_ZERO} on held-out episodes (bootstrap over them)"
    if not decodable:
        stat += f", where the same features' momentum R^2 lies above {POSITIVE_CONTROL} (positive control)"
    control = None if decodable else _momentum_control(features)
    return Claim(f"{target}_{'decodable' if decodable else 'near_zero'}{tag}", "Probes",
                 f"{name} is {'linearly decodable' if decodable else 'near zero (linear R^2 below 0.1)'} "
                 f"from FlowMo-WM's {where}", PROBES, stat, "learned", effect,
                 (lambda ev: [Value("R^2", ev.probes[("flowmo", features, target)], P.PROBE_MOMENTUM_R2, "r2")])
                 if decodable else (lambda ev: []),
                 note=(lambda ev: control(ev)[1]) if control else (lambda ev: ""), control=control)


def _best_learned() -> Claim:
    """FlowMo-WM the best learned planner over both boats (per boat: Table 1's bold success marks)."""
    def values(ev):
        out = []
        for m in MODELS:
            out.append(Value(f"{LABELS[m]} success % (both boats)", ev.success_rate(m), P.PLAN_SUCCESS_PCT[m],
                             "success"))
        return out

    return Claim("best_learned_planner_both", "Planning",
                 "FlowMo-WM has the highest success among learned planners (both boats)", PLAN,
                 f"{PLAN_BOOT}: FlowMo-WM's success minus the best other learned planner's, in points", "planning",
                 lambda ev: ev.success_both("flowmo") - most(*(ev.success_both(m) for m in MODELS[1:])), values,
                 lambda ev: "; ".join(ev.mcnemar("flowmo", m, b) for b in BOATS for m in MODELS[1:]))


def _flow_sensitive(m: str) -> Claim:
    def note(ev):
        t = ev.flow_tests(m)
        sd = ", ".join(f"{b} {np.sign(v) * np.sqrt(abs(v)):.1f}" for b, v in
                       (("twin", 1e4 * t["boats"]["a"]), ("triangle", 1e4 * t["boats"]["b"])))
        return (f"permutation p = {t['boats']['p_greater']:.3g} (twin above triangle), {t['boats']['p_less']:.3g} "
                f"(below); between-family s.d. of success, noise removed (signed): {sd} points; family effect "
                f"(families permuted within task): " + ", ".join(f"{b} p = {t[b]['p']:.3g}" for b in BOATS) +
                "; failure range (max - min), for reference: " +
                ", ".join(f"{b} {ev.flow_spread(m, b).est().text('{:.1f}')}" for b in BOATS))

    def test(ev):
        t = ev.flow_tests(m)["boats"]
        return t["p_greater"], t["p_less"]

    return Claim(f"flow_sensitive_{m}", "Planning",
                 f"the twin boat is more flow-sensitive than the triangle under {LABELS[m]} (\"consistently\")",
                 PLAN, "twin minus triangle between-family variance of success [points^2], binomial noise removed "
                       "(bootstrap over each boat's episodes, stratified by cell); verdict from a permutation test "
                       "of the boat labels within each (task, family) cell",
                 "planning" if m in MODELS else "los",
                 lambda ev: ev.flow_variance(m, "twin") - ev.flow_variance(m, "triangle"), note=note, test=test)


def _table1(m: str, b: str, q: str) -> Claim:
    def value(ev):
        if q == "success_pct":
            ours = ev.success_rate(m, (b,))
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


def _strength_claims() -> list[Claim]:
    """The Discussion's "when the ambient flow magnitude exceeds the vehicle's effective control authority,
    planning can fail even with accurate prediction": failure rises with flow strength relative to the boat's
    authority under every method, and more steeply for the underactuated twin."""
    source = "results/plan/flow_strength.csv, results/plan/episodes.csv"

    def slopes(ev):
        return "; ".join(f"{LABELS[m]}: twin {ev.strength_slope(m, ('twin',)).est().text('{:.1f}')}, triangle "
                         f"{ev.strength_slope(m, ('triangle',)).est().text('{:.1f}')}" for m in METHODS)

    return [
        Claim("strength_raises_failure", "Discussion",
              "failure rises with the flow's strength relative to the boat's authority, under every method", source,
              f"{PLAN_BOOT}: the smallest over the eight methods of failure's least-squares slope against "
              "strength (peak flow / top speed), both boats' episodes, in points per 0.1", "planning",
              lambda ev: least(*(ev.strength_slope(m) for m in METHODS)),
              note=lambda ev: "slope per boat [points per 0.1]: " + slopes(ev)),
        Claim("strength_hurts_twin_most", "Discussion",
              "failure rises with flow strength more steeply for the twin than for the triangle", source,
              f"{PLAN_BOOT}: twin minus triangle slope of failure against strength, averaged over the eight "
              "methods, in points per 0.1", "planning",
              lambda ev: _mean_of([ev.strength_slope(m, ("twin",)) - ev.strength_slope(m, ("triangle",))
                                   for m in METHODS])),
    ]


def _mean_of(stats: list[Boot]) -> Boot:
    """The mean of several statistics, replicate by replicate (NaN replicates drop out of the interval)."""
    return Boot(np.mean([s.point for s in stats]), np.mean([s.boot for s in stats], axis=0))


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
        _heading_trend(),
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
        _probe("local_flow", False, "c"), _probe("drift", False, "c"),
        _best_learned(),
        Claim("learned_better_on_triangle", "Planning",
              "every learned planner succeeds more often on the triangle than on the twin", PLAN,
              f"{PLAN_BOOT}: the smallest triangle-minus-twin success difference over the four, in points",
              "planning", _triangle_easier),
        *(_flow_sensitive(m) for m in METHODS),
        *_strength_claims(),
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


def magnitude(values: list[Value], is_comparable: bool) -> str:
    """How a claim's values sit against the paper's: within, outside, far outside, or not comparable."""
    if not values:
        return ""
    if not is_comparable:
        return "not comparable"
    if all(v.within() for v in values):
        return "within"
    return "far outside" if any(v.far() for v in values) else "outside"


def verdict(effect: Est | None, values: list[Value], is_comparable: bool, test=None, control=(True, "")) -> str:
    """A claim's verdict from its effect's interval (or its permutation ``test``'s one-sided p values), its
    values and whether the run's protocol for it is the paper's; ``control``: its positive control's outcome."""
    if effect is not None or test is not None:
        if test is not None:
            p_for, p_against = test
            against, significant = p_against < ALPHA, p_for < ALPHA
        else:
            against, significant = effect.hi < 0, effect.lo > 0
        if against:
            return "contradicted"
        if not significant or not control[0]:
            return "inconclusive"
        size = magnitude(values, is_comparable)
        if size in ("", "within"):
            return "reproduced" if is_comparable else "direction"
        return MAGNITUDE_FAR if size == "far outside" else "direction"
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
        test = c.test(ev) if c.test is not None else None
        control = c.control(ev) if c.control is not None else (True, "")
        out.append({"claim": c, "effect": eff, "values": values, "comparable": ok, "magnitude": magnitude(values, ok),
                    "verdict": verdict(eff, values, ok, test, control), "note": c.note(ev)})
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


COLUMNS = ("id", "group", "verdict", "claim", "effect", "effect_lo", "effect_hi", "comparable", "magnitude", "values",
           "note", "statistic", "source")


def seed_sources(files: dict) -> tuple[dict, dict]:
    """``write_claims``' per-seed keywords as (seed 0's {model: error file}, {seed: Evidence's replicate
    sources}): ``prediction_<model>`` for seed 0, and ``seed<s>_prediction_<model>``, ``seed<s>_ablation_errors``
    and ``seed<s>_plan_episodes`` for training seed s."""
    errors, replicates = {}, {}
    for key, path in files.items():
        seed, rest = 0, key
        if key.startswith("seed") and "_" in key and key[4:key.index("_")].isdigit():
            seed, rest = int(key[4:key.index("_")]), key[key.index("_") + 1:]
        model = rest.removeprefix("prediction_")
        if seed == 0 and model in MODELS and rest != model:
            errors[model] = path
        elif seed > 0 and rest in ("ablation_errors", "plan_episodes"):
            replicates.setdefault(seed, {"errors": {}})[rest] = path
        elif seed > 0 and model in MODELS and rest != model:
            replicates.setdefault(seed, {"errors": {}})["errors"][model] = path
        else:
            raise FigureError(f"claims: unknown input {key!r} (prediction_<model>, or seed<s>_prediction_<model>, "
                              f"seed<s>_ablation_errors, seed<s>_plan_episodes for training seed s > 0)")
    for seed, src in replicates.items():
        lacking = [k for k in ("ablation_errors", "plan_episodes") if k not in src]
        if lacking:
            raise FigureError(f"claims: training seed {seed} has no {', '.join(lacking)}")
    return errors, replicates


def seeds_sentence(seeds: list[int]) -> str:
    """What the intervals rest on: one training seed, or several and the two-level bootstrap."""
    if len(seeds) == 1:
        return ("One training seed (train.seeds: [0]): the intervals cover the test and planning episodes, not "
                "training; config/seeds.yaml trains three.")
    return (f"{len(seeds)} training seeds ({', '.join(map(str, seeds))}): every bootstrap interval resamples the "
            "seeds, then the episodes within each seed; Table 1's success rates take that bootstrap in place of "
            "Wilson's, and the permutation and McNemar tests and the figures' cells pool the seeds' episodes.")


def write_claims(csv, md, cfg, ablation_errors, probes, plan_episodes, params, train_data, test_data,
                 flow_strength, **runs) -> str:
    """Judge every claim on this run's results; write ``csv`` and ``md`` (grouped by verdict) and return the
    summary lines. ``runs``: the per-window error files of every model and training seed, and every other
    seed's ablation errors and planning episodes (``seed_sources``)."""
    errors, replicates = seed_sources(runs)
    ev = Evidence(cfg, errors, ablation_errors, probes, plan_episodes, params, train_data, test_data, flow_strength,
                  replicates)
    judged = judge(ev, load([REPO_ROOT / f for f in PROFILES["paper"]]))
    n = len(ev.seeds)
    profile = f"{profile_name(cfg)}; {n} training seed{'s' if n > 1 else ''}"
    rows = []
    for j in judged:
        c, e = j["claim"], j["effect"]
        rows.append([c.id, c.group, j["verdict"], c.text, *(("", "", "") if e is None else
                                                           (f"{e.value:.6g}", f"{e.lo:.6g}", f"{e.hi:.6g}")),
                     "yes" if j["comparable"] else "no", j["magnitude"],
                     "; ".join(value_text(v, j["comparable"]) for v in j["values"]), j["note"], c.statistic, c.source])
    write_csv(csv, COLUMNS, rows)
    lines = summary_lines(judged, profile)
    out = [f"# {lines[0]}", "", f"**{lines[1]}**", "",
           "Verdicts (`flowmo.figures.claims`, paper/PROTOCOL.md): *reproduced*: the claim's direction is "
           "significant at 95 % and its values are within tolerance of the paper's; *direction*: significant, "
           "values outside tolerance or not comparable at this profile; *direction, magnitude not reproduced*: "
           "significant at a comparable profile, a value far outside its tolerance (its whole interval beyond "
           "the tolerance table's `far` band); *inconclusive*: the interval spans no effect, or a positive "
           "control failed; *contradicted*: significant the other way; *not comparable*: a value whose protocol "
           "is not the paper's at this profile. Effect: positive where the paper's direction holds, with its "
           "95 % interval. Magnitude: the values against the paper's (within, outside, far outside, not "
           "comparable).", "", choices_sentence(), "", seeds_sentence(ev.seeds), ""]
    for section, keep in (("Claims", lambda j: j["claim"].group != "Table 1"),
                          ("Table 1, entry by entry, and its bold marks", lambda j: j["claim"].group == "Table 1")):
        out += [f"## {section}", ""]
        for v in VERDICTS:
            group = [j for j in judged if keep(j) and j["verdict"] == v]
            if not group:
                continue
            out += [f"### {v} ({len(group)})", "",
                    "| claim | effect [95 % CI] | magnitude | values | statistic | source |",
                    "|---|---|---|---|---|---|"]
            for j in group:
                c = j["claim"]
                eff = "" if j["effect"] is None else j["effect"].text("{:.3g}")
                vals = "<br>".join(value_text(x, j["comparable"]) for x in j["values"])
                if j["note"]:
                    vals = f"{vals}<br>{j['note']}" if vals else j["note"]
                out.append(f"| {c.text} | {eff} | {j['magnitude']} | {vals} | {c.statistic} | `{c.source}` |")
            out.append("")
    out += figure_cells(ev)
    atomic_write_text(md, "\n".join(out))
    return "\n".join(lines)


def figure_cells(ev: Evidence) -> list[str]:
    """The figures' cells with their 95 % Wilson intervals, as the claims report's last section: per-task
    success of the learned planners (Figure 3B/C) and failure per (method, boat, flow family) (the heatmap).
    The paper prints neither as numbers, so they are reported, not judged."""
    out = ["## The figures' cells (reported, not judged: the paper prints no numbers for them)", ""]
    if len(ev.seeds) > 1:
        out += [f"Each cell's episodes pooled over the {len(ev.seeds)} training seeds (n counts them all).", ""]

    def cell(ok) -> str:
        k, n = int(ok.sum()), len(ok)
        return ev.wilson(k, n).text("{:.1f}") + f" (n = {n})"

    for title, methods, by, rate in (
            ("Per-task success % of the learned planners (Figure 3B/C)", MODELS, 0, lambda s: s),
            ("Failure % per flow family (the heatmap, Figure 4)", METHODS, 1, lambda s: 1 - s)):
        for b in BOATS:
            levels = list(dict.fromkeys(k[by] for k in ev.grid[b]))
            out += [f"### {title}: {b}", "", "| method | " + " | ".join(levels) + " |",
                    "|---|" + "---|" * len(levels)]
            group = np.array([k[by] for k in ev.grid[b]])
            for m in methods:
                s = rate(ev.plan[(m, b)]["success"])
                out.append(f"| {LABELS[m]} | " + " | ".join(cell(s[group == v]) for v in levels) + " |")
            out.append("")
    return out
