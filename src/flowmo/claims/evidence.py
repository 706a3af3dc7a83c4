"""The evidence the claims are judged on: every input, read and checked once, with the bootstrap resamples that
make the intervals (``flowmo.claims``)."""

from __future__ import annotations

import json
import re
from collections.abc import Callable
from pathlib import Path

import numpy as np

from flowmo.figures.common import FigureError, read_csv
from flowmo.names import (
    BOATS,
    CONTEXTS,
    FLOW_FAMILIES,
    LABELS,
    MODELS,
    PAPER_METHODS,
    PAPER_MODELS,
    TASKS,
    reported_horizon,
)
from flowmo.seeding import for_train_seed, rng_for
from flowmo.stats import (
    Boot,
    Est,
    boat_dispersion_test,
    boot_episode_mean,
    episode_resamples,
    family_effect_test,
    family_variance,
    least,
    mcnemar,
    seed_draws,
    stratified_draws,
    two_level,
    wilson,
)


class Evidence:
    """The results the claims are judged on, with the bootstrap resamples that make their intervals.

    With several training seeds (``replicates``: {seed: {"errors": {model: file}, "ablation_errors": file,
    "plan_episodes": file}} beside seed 0's files) every statistic is computed on each seed's run and combined
    by the two-level bootstrap (``flowmo.stats.two_level``): resampled seeds, then each drawn seed's own
    episode resample. A learned planner's rates, flow-sensitivity tests and McNemar's tests pool its seeds'
    episodes (cells and tasks told apart by seed); a LOS reference, which no training touches, rests on seed 0's
    run alone (``runs_of``). With seed 0 alone every number is the one-seed run's, unchanged.
    """

    def __init__(self, cfg, errors: dict, ablation_errors, probes, plan_episodes, params, train_data, test_data,
                 flow_strength, replicates: dict | None = None, ceiling=None):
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
                       for r in read_csv(params, ("model", "params", "paper_params")) if r["model"] in PAPER_MODELS}
        self.manifests = {s: json.loads((Path(d) / "manifest.json").read_text())
                          for s, d in (("train", train_data), ("test", test_data))}
        self._pool_plan()
        self._read_strength(flow_strength)
        self._read_ceiling(ceiling, n_boot, seed)

    def _read_run(self, train_seed: int, src: dict, n_boot: int, seed: int) -> dict:
        """One training seed's per-window errors, ablation errors and planning episodes, with its own resamples."""
        from flowmo.evaluate import read_errors

        where = f" (training seed {train_seed})" if train_seed else ""
        missing = [m for m in PAPER_MODELS if m not in src["errors"]]
        if missing:
            raise FigureError(f"no per-window errors of {missing}{where}")
        run = {"seed": train_seed, "errors": {m: read_errors(src["errors"][m], [m]) for m in PAPER_MODELS},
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

    def _read_ceiling(self, path, n_boot, seed):
        """The planner's ceiling's episodes (``results/plan/ceiling_episodes.csv``; None: none), per boat its
        successes, each episode's flow strength and its resamples stratified by cell: ``self.ceiling``. Its
        episodes are the first of each cell of the grid's (``plan.ceiling.episodes``), which no training
        touches: seed 0's grid."""
        from flowmo.plan.cell import CSV_COLUMNS

        self.ceiling = {}
        if path is None:
            return
        got = {}
        for r in read_csv(path, CSV_COLUMNS):
            if r["method"] != "ceiling":
                raise FigureError(f"{path}: holds {r['method']} episodes, not only the planner's ceiling's")
            got[(r["boat"], r["task"], r["flow"], int(r["episode"]))] = int(r["success"])
        for b in BOATS:
            grid = self.runs[0]["grid"][b]
            keys = [k for k in grid if (b, *k) in got]
            if len(keys) != sum(key[0] == b for key in got):
                raise FigureError(f"{path}: {b} episodes of the planner's ceiling that are not the grid's")
            if not keys:
                continue
            at = {k: i for i, k in enumerate(grid)}
            cells = np.array([f"{t}/{f}" for t, f, _ in keys])
            self.ceiling[b] = {"success": np.array([got[(b, *k)] for k in keys], dtype=np.float64),
                               "strength": self.strength[b][[at[k] for k in keys]],
                               "draws": stratified_draws(cells, n_boot, seed, ("claims", "ceiling", b))}

    @staticmethod
    def _read_plan(path, n_boot, seed, train_seed=0) -> dict:
        """One seed's planning episodes: {"plan": {(method, boat): arrays}, "grid": {boat: [(task, family,
        episode)]}, and per boat the episodes' "family" and "cell" labels, the "families" present as indicator
        columns and the "draws" of its stratified resamples}."""
        from flowmo.plan.cell import CSV_COLUMNS

        rows = read_csv(path, CSV_COLUMNS)
        task_rank, flow_rank = ({name: i for i, name in enumerate(names)} for names in (TASKS, FLOW_FAMILIES))
        out = {"plan": {}, "grid": {}, "family": {}, "cell": {}, "families": {}, "draws": {}}
        for b in BOATS:
            by_method = {}
            for r in rows:
                if r["boat"] == b:
                    by_method.setdefault(r["method"], []).append(r)
            missing = [m for m in PAPER_METHODS if m not in by_method]
            if missing:
                raise FigureError(f"{path}: no {b} episodes of {missing}")
            keys = None
            for m in PAPER_METHODS:
                got = sorted(by_method[m],
                             key=lambda r: (task_rank[r["task"]], flow_rank[r["flow"]], int(r["episode"])))
                k = [(r["task"], r["flow"], int(r["episode"])) for r in got]
                if keys is None:
                    keys = k
                elif k != keys:
                    raise FigureError(f"{path}: {LABELS[m]} did not meet the same {b} episodes as "
                                      f"{LABELS[PAPER_METHODS[0]]}")
                out["plan"][(m, b)] = {"success": np.array([int(r["success"]) for r in got], dtype=np.float64),
                                       **{q: np.array([float(r[q]) for r in got])
                                          for q in ("final_distance", "energy", "steps")}}
            out["grid"][b] = keys
            family = out["family"][b] = np.array([f for _, f, _ in keys])
            cells = out["cell"][b] = np.array([f"{t}/{f}" for t, f, _ in keys])
            present = [f for f in FLOW_FAMILIES if (family == f).any()]
            out["families"][b] = (family[:, None] == np.array(present)[None, :]).astype(np.float64)
            out["draws"][b] = stratified_draws(cells, n_boot, seed, for_train_seed(train_seed, "claims", "plan", b))
        return out

    def runs_of(self, m: str) -> list[dict]:
        """The runs a method's statistics rest on: every seed's for a learned planner; seed 0's alone for a LOS
        reference, which no training touches (its cells are the same files for every seed: counting them once
        per seed would count the same episodes several times)."""
        return self.runs if m in MODELS else self.runs[:1]

    def _pool_plan(self):
        """Each method's planning episodes over its runs (``runs_of``), one seed after another: ``plan``, and for
        a learned planner and a LOS reference (``kind``: "learned", "los") the ``grid`` keys, ``cells``,
        ``family_of`` and ``task_of`` labels (a cell and a task told apart by seed where there are several)."""
        self.plan, self.grid, self.cells, self.family_of, self.task_of = {}, {}, {}, {}, {}
        self._flow_tests = {}
        for b in BOATS:
            for r in self.runs[1:]:
                if r["grid"][b] != self.runs[0]["grid"][b]:
                    raise FigureError(f"training seed {r['seed']}'s {b} planning episodes are not seed 0's")
            for kind, runs in (("learned", self.runs), ("los", self.runs[:1])):
                keys = self.grid[(kind, b)] = [k for r in runs for k in r["grid"][b]]
                tag = [f"{r['seed']}/" if len(runs) > 1 else "" for r in runs for _ in r["grid"][b]]
                self.cells[(kind, b)] = np.array([f"{g}{t}/{f}" for g, (t, f, _) in zip(tag, keys)])
                self.task_of[(kind, b)] = np.array([f"{g}{t}" for g, (t, _, _) in zip(tag, keys)])
                self.family_of[(kind, b)] = np.array([f for _, f, _ in keys])
        for key in self.runs[0]["plan"]:
            self.plan[key] = {q: np.concatenate([r["plan"][key][q] for r in self.runs_of(key[0])])
                              for q in self.runs[0]["plan"][key]}

    @staticmethod
    def kind(m: str) -> str:
        """"learned" or "los": which of ``grid``, ``cells``, ``family_of`` and ``task_of`` a method's episodes take."""
        return "learned" if m in MODELS else "los"

    def _across(self, per_run: Callable[[dict], Boot], m: str | None = None) -> Boot:
        """A statistic over the training seeds (``two_level``): the one seed's own where there is one, and seed
        0's for a LOS reference ``m`` (``runs_of``)."""
        runs = self.runs if m is None else self.runs_of(m)
        stats = [per_run(r) for r in runs]
        return Boot(*two_level([x.point for x in stats], [x.boot for x in stats],
                               self.seed_counts if len(runs) > 1 else None))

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
        return self._across(lambda r: self._quantity(r, m, b, q), m)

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
        return self._across(one, m)

    def success_rate(self, m: str, boats=BOATS) -> Est:
        """Success % of ``m`` over ``boats``' episodes: its Wilson interval with one seed; with several, the
        two-level bootstrap (a Wilson interval on the pooled episodes would ignore the seeds' spread)."""
        if len(self.runs_of(m)) > 1:
            return (self.quantity(m, boats[0], "success_pct") if len(boats) == 1 else self.success_both(m)).est()
        k = int(sum(self.plan[(m, b)]["success"].sum() for b in boats))
        return self.wilson(k, sum(len(self.plan[(m, b)]["success"]) for b in boats))

    def flow_spread(self, m: str, b: str) -> Boot:
        """Max minus min failure % across the flow families (the heatmap row's range)."""
        def one(r):
            s, w, one_hot = r["plan"][(m, b)]["success"], r["draws"][b], r["families"][b]
            size = one_hot.sum(axis=0)
            point = 100 * (1 - (s @ one_hot) / size)
            boot = 100 * (1 - (w @ (s[:, None] * one_hot)) / size)
            return Boot(point.max() - point.min(), boot.max(axis=1) - boot.min(axis=1))
        return self._across(one, m)

    def flow_variance(self, m: str, b: str) -> Boot:
        """The between-family variance of success in points^2, binomial noise removed (``family_variance``),
        with its bootstrap over the boat's episodes (stratified by cell). The replicates are shifted by their
        bias: resampled within a cell, an episode repeats, so a replicate's noise term averages (n - 1) / n of
        the estimate's and the replicates centre on the uncorrected variance instead of the estimate."""
        def one(r):
            s, family, cells = r["plan"][(m, b)]["success"], r["family"][b], r["cell"][b]
            point = 1e4 * family_variance(s, family, cells)
            boot = 1e4 * family_variance(s, family, cells, r["draws"][b])
            return Boot(point, boot - (boot.mean() - point))
        return self._across(one, m)

    def flow_tests(self, m: str) -> dict:
        """The flow-sensitivity tests of method ``m``: twin against triangle (``boat_dispersion_test``) and each
        boat's family effect (``family_effect_test``), as many permutations as bootstrap resamples, on every
        seed's episodes (permuted within a seed's cells and tasks; seed 0's alone for a LOS reference)."""
        if m not in self._flow_tests:
            k = self.kind(m)
            if self.grid[(k, "twin")] != self.grid[(k, "triangle")]:
                raise FigureError("the twin and the triangle did not meet the same grid of tasks, families and "
                                  "episodes: their flow sensitivity cannot be compared")
            n, seed = int(self.cfg["eval"]["bootstrap"]), self.cfg["seed"]
            family, cells, task = self.family_of[(k, "twin")], self.cells[(k, "twin")], self.task_of[(k, "twin")]
            out = {"boats": boat_dispersion_test(self.plan[(m, "twin")]["success"],
                                                 self.plan[(m, "triangle")]["success"], family, cells, n,
                                                 rng_for(seed, "permutation", "claims", "flow_sensitivity", m))}
            for b in BOATS:
                out[b] = family_effect_test(self.plan[(m, b)]["success"], family, task, n,
                                            rng_for(seed, "permutation", "claims", "family_effect", m, b))
            self._flow_tests[m] = out
        return self._flow_tests[m]

    def ceiling_slope(self, boat: str) -> Boot:
        """The planner's ceiling's failure slope against flow strength on ``boat``, in points per 0.1 of
        strength, with the bootstrap over its episodes stratified by cell (NaN without its episodes)."""
        c = self.ceiling.get(boat)
        if c is None:
            return Boot(np.nan, np.full(int(self.cfg["eval"]["bootstrap"]), np.nan))
        y = 100 * (1 - c["success"])
        return Boot(_slope(c["strength"], y, np.ones_like(y)), _slope(c["strength"], y, c["draws"]))

    def ceiling_strongest(self, boat: str):
        """The planner's ceiling on ``boat`` in the strongest flow-strength bin its episodes reach: (bin label,
        failures, episodes, failure % with its Wilson interval as an ``Est``); None without its episodes."""
        from flowmo.plan.calibration import strength_bin, strength_bin_label

        c = self.ceiling.get(boat)
        if c is None:
            return None
        bins = strength_bin(c["strength"])
        top = bins == bins.max()
        k, n = int((1 - c["success"][top]).sum()), int(top.sum())
        return strength_bin_label(int(bins.max())), k, n, self.wilson(k, n)

    def strength_slope(self, m: str, boats=BOATS) -> Boot:
        """Failure's least-squares slope against flow strength, in points per 0.1 of strength, over the
        episodes of ``boats`` (each boat's strength relative to its own authority), with the bootstrap over
        the shared episodes (stratified by cell, each boat's own draws). NaN where the strength does not vary."""
        x = np.concatenate([self.strength[b] for b in boats])

        def one(r):
            y = np.concatenate([100 * (1 - r["plan"][(m, b)]["success"]) for b in boats])
            w = np.concatenate([r["draws"][b] for b in boats], axis=1)
            return Boot(_slope(x, y, np.ones_like(x)), _slope(x, y, w))

        return self._across(one, m)

    def wilson(self, successes, n) -> Est:
        lo, hi = wilson(successes, n)
        return Est(100 * successes / n, 100 * float(lo), 100 * float(hi))

    def mcnemar(self, a: str, b_: str, boat: str) -> str:
        t = mcnemar(self.plan[(a, boat)]["success"], self.plan[(b_, boat)]["success"])
        return f"{LABELS[a]} vs {LABELS[b_]} ({boat}): {t['a_only']}:{t['b_only']} discordant, p = {t['p']:.2g}"

    def counts(self) -> dict:
        """The protocol counts this run used, from its datasets, config and planning episodes."""
        b0 = self.runs[0]["plan"][(PAPER_METHODS[0], BOATS[0])]["success"]
        cells = np.array([f"{t}/{f}" for t, f, _ in self.runs[0]["grid"][BOATS[0]]])
        tasks = {c.split("/")[0] for c in cells}
        flows = {c.split("/")[1] for c in cells}
        return {**data_counts(self.cfg, self.manifests["train"], self.manifests["test"]),
                "episodes_per_cell": len(b0) // len(set(cells)), "episodes_per_bar": len(b0) // len(tasks),
                "episodes_per_heatmap_cell": len(b0) // len(flows), "episodes_per_boat_and_method": len(b0)}


def _slope(x, y, weights):
    """The weighted least-squares slope of ``y`` against ``x`` per 0.1 of ``x``, for weights (N,) or (B, N) (one
    slope per row); NaN where ``x`` does not vary."""
    n = weights.sum(axis=-1)
    mx, my = weights @ x / n, weights @ y / n
    var = weights @ (x * x) / n - mx * mx
    with np.errstate(invalid="ignore", divide="ignore"):
        return 0.1 * (weights @ (x * y) / n - mx * my) / np.where(var > 1e-15, var, np.nan)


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


def seed_sources(files: dict) -> tuple[dict, dict]:
    """``write_claims``' per-seed keywords as (seed 0's {model: error file}, {seed: Evidence's replicate
    sources}): ``prediction_<model>`` for seed 0, and ``seed<s>_prediction_<model>``, ``seed<s>_ablation_errors``
    and ``seed<s>_plan_episodes`` for training seed s."""
    errors, replicates = {}, {}
    for key, path in files.items():
        tagged = re.fullmatch(r"seed(\d+)_(.+)", key)
        seed, rest = (int(tagged[1]), tagged[2]) if tagged else (0, key)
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
