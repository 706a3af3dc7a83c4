"""Frozen linear probes of the learned factors (paper: "Representation analysis").

Features, from the trained and frozen models on the evaluation windows of
the test split: FlowMo-WM's z_t, c_t and [z_t, c_t]; each comparison model's
latent state at t (lewm: z_t; rssm: [h_t, s_t], posterior mean; tdmpc2: the
SimNorm latent z_t).  Targets, for analysis only (never seen in training):

* ``momentum``: the body-frame velocity state (u, v, r) at t: surge and sway
  velocity over ground and yaw rate;
* ``local_flow``: the world-frame flow velocity (V_x, V_y) at the vehicle at t;
* ``drift``: the episode-level drift, the episode's mean flow velocity
  (mean V_x, mean V_y) along its states;
* ``flow_family``: which of the ten hidden flow families the episode has, as
  its indicators (one column per family present among both halves' episodes,
  below): not one of the paper's probes, a diagnostic of what the context c_t
  holds of the flow beyond its local value.

Fit on the windows of one half of the test episodes (even episode index),
score on the other half (odd): disjoint episodes.  Features are standardized
on the fit set; ridge regression with its penalty chosen over the grid
``eval.probe_alphas`` by ``PROBE_FOLDS``-fold cross-validation grouped by
episode within the fit half (``ridge_probe``: a window's neighbours of its own
episode are never in the fold that predicts it, as they are under
leave-one-out, which picks too small a penalty on correlated windows), then
refitted on the whole fit half at that penalty; R^2 averaged uniformly over a
target's components.  The penalty of every probe is in the log; one chosen at
an edge of the grid is refused unless the cross-validated error is flat there
(``EDGE_TOLERANCE``), and then flagged in the log.  Its 95 % interval: the fitted probe's
score-set R^2 under ``eval.bootstrap`` resamples of the score episodes (the
same resamples for every model, feature set and target).

With several training seeds (``train.seeds``) each seed's model is probed on
its own, and a row is their two-level bootstrap (``flowmo.stats.two_level``):
R^2 the mean over the seeds, its interval from resampling seeds, then score
episodes within a seed.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path

import numpy as np
from sklearn.linear_model import Ridge
from sklearn.metrics import r2_score
from sklearn.model_selection import GridSearchCV, GroupKFold
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

from flowmo.evaluate import EvaluationError, encode_all, eval_model, eval_setup
from flowmo.io import write_csv
from flowmo.names import FLOW_FAMILIES, PROBE_TARGETS
from flowmo.seeding import for_train_seed
from flowmo.stats import boot_r2, episode_draws, percentile_interval, seed_draws, two_level


def probe_targets(ds, windows: np.ndarray) -> dict[str, np.ndarray]:
    ep, t = windows[:, 0], windows[:, 1]
    return {
        "momentum": ds["states"][ep, t, 3:6],
        "local_flow": ds["local_flow"][ep, t],
        "drift": ds["drift"][ep, :2],
        "flow_family": (ds["flow_family"][ep][:, None] == np.arange(len(FLOW_FAMILIES))[None, :]).astype(
            np.float64),
    }


def informative_columns(y: np.ndarray, fit: np.ndarray) -> np.ndarray:
    """The target columns that vary in both the fit and the score set: a family's indicator where both halves
    hold episodes with and without it (R^2 of a column constant in the score set is undefined)."""
    return np.flatnonzero((y[fit].std(axis=0) > 0) & (y[~fit].std(axis=0) > 0))


def features(net, state) -> dict[str, np.ndarray]:
    """Named float64 feature matrices of a model's latent state (its ``probe_features``)."""
    return {k: v.double().cpu().numpy() for k, v in net.probe_features(state).items()}


#: Folds of the penalty's cross-validation, grouped by episode within the fit half (``GroupKFold``, unshuffled:
#: deterministic). The fit half must hold at least this many episodes.
PROBE_FOLDS = 5
#: A penalty at an edge of its grid stands only where one more grid step inward changes the cross-validated error
#: (mean squared error over the target's components, each in units of its fit-half variance: R^2 units) by at
#: most this much: the error is flat there, and a wider grid would not move the probe. Otherwise it is refused.
EDGE_TOLERANCE = 1e-3


class PenaltyAtEdge(EvaluationError):
    """A probe's cross-validated penalty at an edge of its grid, with the error still changing there."""


@dataclass(frozen=True)
class Probe:
    """One fitted probe: the score set's predictions and how its penalty was chosen."""

    y_hat: np.ndarray  # (score windows, target components)
    alpha: float  # the chosen penalty
    index: int  # its place in the grid
    cv_error: np.ndarray  # the grouped cross-validated error at every penalty of the grid (R^2 units)
    edge: str  # "low" or "high" where the penalty is at that edge of the grid (where the error is flat), else ""


def ridge_probe(x_fit, y_fit, x_score, alphas, groups, folds: int = PROBE_FOLDS, label: str = "probe") -> Probe:
    """A standardized ridge probe fitted on the fit set, its penalty chosen over the grid ``alphas`` by
    ``folds``-fold cross-validation grouped by ``groups`` (each fit row's episode): every fold's held-out
    episodes are predicted by a probe standardized and fitted on the other folds' episodes only (the scaler is
    part of the cross-validated pipeline). The criterion is the mean over the target's components of the squared
    error in units of the component's fit-set variance, the R^2 the probe is scored by, averaged over the folds;
    ties go to the smaller penalty. The probe is then refitted on the whole fit set at the chosen penalty and
    predicts the score set. Refused: fewer episodes than folds, and a penalty at an edge of the grid where the
    error is not flat (``EDGE_TOLERANCE``); ``label`` names the probe in the message."""
    alphas = np.asarray(alphas, dtype=np.float64)
    if alphas.ndim != 1 or len(alphas) < 3 or not (np.all(alphas > 0) and np.all(np.diff(alphas) > 0)):
        raise EvaluationError(f"{label}: the penalty grid must be at least 3 increasing positive values")
    x_fit = np.asarray(x_fit, dtype=np.float64)
    y_fit = np.asarray(y_fit, dtype=np.float64).reshape(len(x_fit), -1)
    groups = np.asarray(groups)
    if groups.shape != (len(x_fit),):
        raise EvaluationError(f"{label}: {groups.shape} groups for {len(x_fit)} fit rows")
    n_groups = len(np.unique(groups))
    if n_groups < int(folds):
        raise EvaluationError(f"{label}: the fit set holds {n_groups} episodes, fewer than the {int(folds)} folds of "
                              "the penalty's cross-validation grouped by episode")
    scale = y_fit.std(axis=0)
    scale[scale == 0] = 1.0  # a constant column: predicted exactly at any penalty, it weighs nothing
    search = GridSearchCV(make_pipeline(StandardScaler(), Ridge()), {"ridge__alpha": list(alphas)},
                          scoring="neg_mean_squared_error", cv=GroupKFold(n_splits=int(folds)), refit=False,
                          error_score="raise")
    search.fit(x_fit, y_fit / scale, groups=groups)
    cv_error = -np.asarray(search.cv_results_["mean_test_score"], dtype=np.float64)
    i = int(np.argmin(cv_error))
    edge = "low" if i == 0 else "high" if i == len(alphas) - 1 else ""
    if edge:
        step = abs(cv_error[i] - cv_error[1 if edge == "low" else i - 1])
        if not step <= EDGE_TOLERANCE:
            raise PenaltyAtEdge(
                f"{label}: the ridge penalty chosen by grouped cross-validation, {alphas[i]:.3g}, is at the {edge} "
                f"edge of its grid [{alphas[0]:.3g}, {alphas[-1]:.3g}], and the cross-validated error still changes "
                f"by {step:.2g} over the last grid step (tolerance {EDGE_TOLERANCE:g}): widen the grid "
                f"(eval.probe_alphas) {'down' if edge == 'low' else 'up'}ward")
    probe = make_pipeline(StandardScaler(), Ridge(alpha=float(alphas[i])))
    probe.fit(x_fit, y_fit)
    return Probe(probe.predict(np.asarray(x_score, dtype=np.float64)).reshape(len(x_score), -1), float(alphas[i]),
                 i, cv_error, edge)


def fit_probe(x_fit, y_fit, x_score, alphas, groups=None, folds: int = PROBE_FOLDS) -> np.ndarray:
    """The score set's predictions of ``ridge_probe``. Rows that are windows of episodes need their episode as
    ``groups`` (``run_probes`` passes it); without, each row is its own group, right only for independent rows."""
    groups = np.arange(len(x_fit)) if groups is None else groups
    return ridge_probe(x_fit, y_fit, x_score, alphas, groups, folds).y_hat


def penalty_note(fits) -> str:
    """The log's words for a probe's chosen penalties ``fits`` (``Probe`` per training seed)."""
    return ("penalty " if len(fits) == 1 else "penalties ") + ", ".join(
        f"{f.alpha:.3g}" + (f" ({f.edge} edge, flat)" if f.edge else "") for f in fits)


COLUMNS = ("model", "features", "target", "r2", "lo", "hi", "n_fit", "n_score")


def seed_files(model_files: dict) -> dict[str, dict[int, str]]:
    """{model: {training seed: file}} from ``run_probes``' keywords: ``name`` for seed 0, ``name/s`` for seed s."""
    out: dict[str, dict[int, str]] = {}
    for key, path in model_files.items():
        name, _, seed = key.partition("/")
        if seed and not (seed.isdigit() and int(seed) > 0):
            raise EvaluationError(f"probes: model file key {key!r} is not NAME or NAME/SEED (a positive integer)")
        out.setdefault(name, {})[int(seed or 0)] = path
    for name, files in out.items():
        if 0 not in files:
            raise EvaluationError(f"probes: {name} has files of training seeds {sorted(files)} but not of seed 0")
    return {name: dict(sorted(files.items())) for name, files in out.items()}


def run_probes(cfg: dict, data, table, log=print, **model_files) -> Path:
    """Probe every model of ``model_files`` (name=file; name/s=file for training seed s) on the test split
    ``data``: CSV ``table`` (model, features, target, r2, lo, hi, n_fit, n_score)."""
    ds, batcher, windows = eval_setup(cfg, data)
    fit = windows[:, 0] % 2 == 0
    if fit.all() or not fit.any():
        raise EvaluationError("probes need evaluation windows from both even and odd test episodes")
    episodes = len(np.unique(windows[fit, 0]))
    if episodes < PROBE_FOLDS:
        raise EvaluationError(f"probes: the fit half holds the windows of {episodes} test episodes (even index), "
                              f"fewer than the {PROBE_FOLDS} folds of the penalty's cross-validation grouped by "
                              "episode; give the test split more episodes (data.test_episodes) or more windows "
                              "(eval.windows)")
    lo, hi, n = cfg["eval"]["probe_alphas"]
    alphas = np.logspace(lo, hi, int(n))
    log(f"probe penalties: logspace({lo:g}, {hi:g}, {int(n)}), chosen by {PROBE_FOLDS}-fold cross-validation "
        f"grouped by episode within the fit half ({episodes} episodes, {int(fit.sum())} windows)")
    targets = probe_targets(ds, windows)
    n_boot = int(cfg["eval"]["bootstrap"])
    rows = []
    for name, files in seed_files(model_files).items():
        seeds = list(files)
        counts = seed_draws(len(seeds), n_boot, cfg["seed"], "probes") if len(seeds) > 1 else None
        scored: dict = {}  # (features, target) -> ([R^2 per seed], [replicates per seed], [Probe per seed])
        for train_seed, path in files.items():
            draws = episode_draws(windows[~fit, 0], n_boot, cfg["seed"], for_train_seed(train_seed, "probes"))
            net = eval_model(cfg, name, path, batcher)
            state = encode_all(net, batcher, windows, int(cfg["eval"]["batch"]), stage=f"probes of {name}")[0]
            for fname, x in features(net, state).items():
                for tname in PROBE_TARGETS:
                    y = targets[tname].reshape(len(windows), -1)
                    if tname == "flow_family":
                        y = y[:, informative_columns(y, fit)]
                        if y.shape[1] == 0:
                            log(f"{name} {fname:6s} -> {tname:10s} skipped: no family varies in both halves")
                            continue
                    which = f"probes: {name}{f' (training seed {train_seed})' if train_seed else ''} {fname} -> {tname}"
                    probe = ridge_probe(x[fit], y[fit], x[~fit], alphas, windows[fit, 0], label=which)
                    if probe.edge:
                        log(f"WARNING {which}: penalty {probe.alpha:.3g} at the {probe.edge} edge of "
                            f"eval.probe_alphas; the cross-validated error is flat there (within {EDGE_TOLERANCE:g} "
                            "over the last grid step), so a wider grid would not move this probe")
                    got = scored.setdefault((fname, tname), ([], [], []))
                    got[0].append(r2_score(y[~fit], probe.y_hat, multioutput="uniform_average"))
                    got[1].append(boot_r2(y[~fit], probe.y_hat, draws))
                    got[2].append(probe)
        for (fname, tname), (points, boots, fits) in scored.items():
            r2, boot = two_level(points, boots, counts)
            if not np.isfinite(boot).all():  # resamples in which no column varies carry no R^2
                boot = boot[np.isfinite(boot)]
            lo, hi = percentile_interval(boot)
            rows.append([name, fname, tname, f"{r2:.6f}", f"{lo:.6f}", f"{hi:.6f}", int(fit.sum()),
                         int((~fit).sum())])
            over = f" over training seeds {seeds}" if len(seeds) > 1 else ""
            log(f"{name} {fname:6s} -> {tname:10s} R^2 {r2:+.3f} [{lo:+.3f}, {hi:+.3f}]{over}, {penalty_note(fits)}")
    write_csv(table, COLUMNS, rows)
    return Path(table)
