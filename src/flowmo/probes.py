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
on the fit set; ridge regression with its penalty chosen by efficient
leave-one-out cross-validation over ``eval.probe_alphas``; R^2 averaged
uniformly over a target's components.  Its 95 % interval: the fitted probe's
score-set R^2 under ``eval.bootstrap`` resamples of the score episodes (the
same resamples for every model, feature set and target).

With several training seeds (``train.seeds``) each seed's model is probed on
its own, and a row is their two-level bootstrap (``flowmo.stats.two_level``):
R^2 the mean over the seeds, its interval from resampling seeds, then score
episodes within a seed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
from sklearn.linear_model import RidgeCV
from sklearn.metrics import r2_score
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


def fit_probe(x_fit, y_fit, x_score, alphas) -> np.ndarray:
    """The score set's predictions of a standardized ridge probe fitted on the fit set."""
    probe = make_pipeline(StandardScaler(), RidgeCV(alphas=alphas))
    probe.fit(x_fit, y_fit)
    return probe.predict(x_score).reshape(len(x_score), -1)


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
    lo, hi, n = cfg["eval"]["probe_alphas"]
    alphas = np.logspace(lo, hi, int(n))
    targets = probe_targets(ds, windows)
    n_boot = int(cfg["eval"]["bootstrap"])
    rows = []
    for name, files in seed_files(model_files).items():
        seeds = list(files)
        counts = seed_draws(len(seeds), n_boot, cfg["seed"], "probes") if len(seeds) > 1 else None
        scored: dict = {}  # (features, target) -> ([R^2 per seed], [replicates per seed])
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
                    y_hat = fit_probe(x[fit], y[fit], x[~fit], alphas)
                    got = scored.setdefault((fname, tname), ([], []))
                    got[0].append(r2_score(y[~fit], y_hat, multioutput="uniform_average"))
                    got[1].append(boot_r2(y[~fit], y_hat, draws))
        for (fname, tname), (points, boots) in scored.items():
            r2, boot = two_level(points, boots, counts)
            if not np.isfinite(boot).all():  # resamples in which no column varies carry no R^2
                boot = boot[np.isfinite(boot)]
            lo, hi = percentile_interval(boot)
            rows.append([name, fname, tname, f"{r2:.6f}", f"{lo:.6f}", f"{hi:.6f}", int(fit.sum()),
                         int((~fit).sum())])
            over = f" over training seeds {seeds}" if len(seeds) > 1 else ""
            log(f"{name} {fname:6s} -> {tname:10s} R^2 {r2:+.3f} [{lo:+.3f}, {hi:+.3f}]{over}")
    write_csv(table, COLUMNS, rows)
    return Path(table)
