"""Flows outside the training distribution (paper: Discussion, "the inferred context may extrapolate poorly").

Each split of ``ood.splits`` (``flowmo.data.split_config``: the test split's boats, modes and steps, with flow
ranges beyond the training ranges, or families training never saw) is evaluated, never trained on:

* ``evaluate_ood``: every model's open-loop error on ``windows`` windows of the split, and FlowMo-WM's with zero
  and shuffled context (``flowmo.evaluate``'s metrics, bootstrap and derangement), per horizon, with each
  window's errors and its flow: the mean flow speed and the mean spatial gradient of the flow at the boat's
  true positions over the predicted horizon (``window_flow``).
* ``summarize_ood``: pos@1, pos@20 and pos@60 of every model on the test split, on the test split restricted to
  each OOD split's families, and on each OOD split, with FlowMo-WM's margin over the closest comparison model and
  the context's benefit (zero minus inferred context), paired bootstraps over each split's episodes; and every
  model's pos@60 in bins of window flow speed and flow gradient (the supplementary figure ``ood_strength``).

Nothing here is judged: the paper hedges ("may"), so the claims report gives these rows as reported.
"""

from __future__ import annotations

import csv
from pathlib import Path

import numpy as np

from flowmo.data import OOD, dataset_flows, load_dataset
from flowmo.errors import FlowmoError
from flowmo.io import atomic_write_bytes, npz_bytes, write_csv
from flowmo.names import FLOW_FAMILIES, MODELS, PAPER_MODELS, reported_horizon
from flowmo.stats import boot_episode_mean, episode_resamples, percentile_interval

#: The summary's open-loop statistics: position error at these horizons (``reported_horizon``).
HORIZONS = (1, 20, 60)
#: FlowMo-WM's ablated contexts, as labels of the OOD split's errors.
ABLATED = ("zero", "shuffled")
#: The per-window flow covariates and their bins' edges [m/s], [1/s] (the last bin is open).
COVARIATES = {"flow_speed": (0.0, 0.05, 0.1, 0.15, 0.2, 0.25, 0.3, 0.4, 0.5, 0.6, 0.7),
              "flow_gradient": (0.0, 0.025, 0.05, 0.1, 0.2, 0.4, 0.8, 1.6)}
#: A bin's smallest count of windows and of episodes: fewer are not summarized.
MIN_WINDOWS, MIN_EPISODES = 20, 4
#: Finite-difference step of the flow gradient [m].
EPS = 1e-3


class OODError(FlowmoError, ValueError):
    """Inputs of the out-of-distribution evaluation that are not what they should be."""


def label(model: str, context: str = "inferred") -> str:
    """An errors file's label: the model's name, or FlowMo-WM's ablated context as ``flowmo:<context>``."""
    return model if context == "inferred" else f"{model}:{context}"


def window_flow(ds, windows: np.ndarray, horizon: int) -> dict[str, np.ndarray]:
    """Each window's flow along the boat's true future positions p_{t+1..t+H}: ``flow_speed``, the mean of
    |V(p)| [m/s], and ``flow_gradient``, the mean Frobenius norm of the Jacobian dV/dp [1/s] (central
    differences of ``EPS``), both (N,)."""
    flows = dataset_flows(ds)
    steps = np.arange(1, horizon + 1)
    speed, grad = np.zeros(len(windows)), np.zeros(len(windows))
    for e in np.unique(windows[:, 0]):
        rows = np.flatnonzero(windows[:, 0] == e)
        p = ds["states"][e, windows[rows, 1][:, None] + steps[None, :], :2]
        v = flows[e].velocity(p)
        speed[rows] = np.linalg.norm(v, axis=-1).mean(-1)
        jac = [(flows[e].velocity(p + d) - flows[e].velocity(p - d)) / (2 * EPS)
               for d in (np.array([EPS, 0.0]), np.array([0.0, EPS]))]
        grad[rows] = np.sqrt(sum((j ** 2).sum(-1) for j in jac)).mean(-1)
    return {"flow_speed": speed, "flow_gradient": grad}


def ood_windows(ds, cfg: dict, ood: str) -> np.ndarray:
    """The split's evaluation windows: ``ood.splits.<ood>.windows`` drawn once, seeded by the split's name."""
    from flowmo.windows import draw_pool, window_index

    all_w = window_index(ds.n_episodes, ds.steps, cfg["windows"]["horizon"])
    n = min(int(cfg["ood"]["splits"][ood]["windows"]), len(all_w))
    return draw_pool(all_w, n, cfg["seed"], f"eval/{OOD}{ood}")


def evaluate_ood(cfg: dict, ood: str, data, prediction, errors, log=print, **model_files) -> Path:
    """Every model's open-loop error on the split ``ood`` (``data``), and FlowMo-WM's with zero and shuffled
    context: CSV ``prediction`` (label, h, metric, mean, lo, hi) and the per-window ``errors`` (.npz: the
    labels' errors, ``episode``, ``t``, ``flow_family`` and ``window_flow``'s covariates). ``model_files``:
    {model: file} of every registered model."""
    from flowmo.device import resolve_device
    from flowmo.evaluate import COLUMNS, derangement, encode_all, eval_model, metric_rows, rollout_all, window_errors
    from flowmo.windows import WindowBatcher

    missing = [m for m in MODELS if m not in model_files]
    if missing or set(model_files) - set(MODELS):
        raise OODError(f"evaluate_ood takes one file per registered model ({', '.join(MODELS)}); got "
                       f"{', '.join(sorted(model_files)) or 'none'}")
    ds = load_dataset(data, expect={"split": OOD + ood})
    batcher = WindowBatcher.for_config(ds, cfg, resolve_device(cfg["train"]["device"], "train.device"))
    windows = ood_windows(ds, cfg, ood)
    chunk, episodes = int(cfg["eval"]["batch"]), windows[:, 0]
    rows, err = [], {}
    for model in MODELS:
        net = eval_model(cfg, model, model_files[model], batcher)
        state, fut, target = encode_all(net, batcher, windows, chunk, f"{ood} evaluation")
        contexts = ("inferred", *ABLATED) if model == "flowmo" else ("inferred",)
        perm = derangement(len(windows), cfg["seed"])
        for context in contexts:
            name = label(model, context)
            new = window_errors(name, rollout_all(net, state, fut, chunk, context, perm, f"{ood} evaluation"),
                                target)
            rows += metric_rows(name, new, episodes, cfg, f"{OOD}{ood}/{name}")
            err.update(new)
            pos = new[f"{name}/position"]
            log(f"{ood}: {name} " + ", ".join(f"pos@{h} {pos[:, reported_horizon(h, pos.shape[1]) - 1].mean():.3f}"
                                              for h in HORIZONS))
    cov = window_flow(ds, windows, int(cfg["windows"]["horizon"]))
    write_csv(prediction, ("label", *COLUMNS), rows)
    atomic_write_bytes(errors, npz_bytes({**err, **cov, "episode": episodes.astype(np.int64),
                                          "t": windows[:, 1].astype(np.int64),
                                          "flow_family": ds["flow_family"][episodes].astype(np.int64)}))
    log(f"{ood}: {len(windows)} windows from {len(np.unique(episodes))} episodes; mean flow speed "
        f"{cov['flow_speed'].mean():.3f} m/s, gradient {cov['flow_gradient'].mean():.3f} 1/s")
    return Path(prediction)


def split_errors(cfg: dict, test_data, test_errors: dict, ablation_errors, ood_inputs: dict) -> dict:
    """{split: {"position": {label: (N, H)}, "episode", "flow_family", covariates}} for the test split and every
    OOD split. ``test_errors``: {model: errors file of its test evaluation}; ``ood_inputs``: {name: (data,
    errors)}."""
    from flowmo.evaluate import eval_windows, read_errors

    ds = load_dataset(test_data, expect={"split": "test"})
    windows = eval_windows(ds, cfg)
    pos = {m: read_errors(test_errors[m], [m])[f"{m}/position"] for m in MODELS}
    abl = read_errors(ablation_errors, ("inferred", *ABLATED))
    pos.update({label("flowmo", c): abl[f"{c}/position"] for c in ABLATED})
    out = {"test": {"position": pos, "episode": windows[:, 0], "flow_family": ds["flow_family"][windows[:, 0]],
                    **window_flow(ds, windows, int(cfg["windows"]["horizon"]))}}
    for name, (data, errors) in ood_inputs.items():
        labels = [*MODELS, *(label("flowmo", c) for c in ABLATED)]
        z = read_errors(errors, labels)
        n_episodes = load_dataset(data, expect={"split": OOD + name}).n_episodes
        if len(z["episode"]) and not 0 <= z["episode"].min() <= z["episode"].max() < n_episodes:
            raise OODError(f"{errors}: episodes outside its split's {n_episodes} ({data}): not that split's errors")
        out[name] = {"position": {x: z[f"{x}/position"] for x in labels}, "episode": z["episode"],
                     "flow_family": z["flow_family"], **{k: z[k] for k in COVARIATES}}
    for name, s in out.items():
        n = len(s["episode"])
        bad = [x for x, v in s["position"].items() if v.shape[0] != n or not np.isfinite(v).all()]
        if bad:
            raise OODError(f"{name}: per-window errors of {bad} are not finite arrays of its {n} windows")
    return out


def _subset(s: dict, keep: np.ndarray) -> dict:
    return {"position": {x: v[keep] for x, v in s["position"].items()},
            **{k: v[keep] for k, v in s.items() if k != "position"}}


def _stat_rows(split: str, s: dict, cfg: dict) -> list[list]:
    """Rows (split, label, statistic, mean, lo, hi, windows, episodes) of one split's windows."""
    n_boot, seed = int(cfg["eval"]["bootstrap"]), cfg["seed"]
    draws, inv = episode_resamples(s["episode"], n_boot, seed, ("ood", split))
    horizon = next(iter(s["position"].values())).shape[1]
    cols = [reported_horizon(h, horizon) - 1 for h in HORIZONS]
    means = {x: (v[:, cols].mean(0), boot_episode_mean(v[:, cols], draws, inv)) for x, v in s["position"].items()}
    size = [len(s["episode"]), len(np.unique(s["episode"]))]
    rows = []

    def row(name, stat, point, boot):
        lo, hi = percentile_interval(boot)
        rows.append([split, name, stat, f"{point:.6f}", f"{lo:.6f}", f"{hi:.6f}", *size])

    for x, (point, boot) in means.items():
        for j, h in enumerate(HORIZONS):
            row(x, f"pos@{h}", point[j], boot[:, j])
    others = [m for m in PAPER_MODELS[1:] if m in means]
    for j, h in enumerate(HORIZONS):
        closest = np.min([means[m][0][j] for m in others])
        closest_boot = np.min([means[m][1][:, j] for m in others], axis=0)
        row("margin", f"pos@{h}", closest - means["flowmo"][0][j], closest_boot - means["flowmo"][1][:, j])
        zero = means[label("flowmo", "zero")]
        row("context_benefit", f"pos@{h}", zero[0][j] - means["flowmo"][0][j], zero[1][:, j] - means["flowmo"][1][:, j])
    for k in COVARIATES:
        row("windows", k, s[k].mean(), boot_episode_mean(s[k], draws, inv))
    return rows


def _bin_rows(split: str, s: dict, cfg: dict) -> list[list]:
    """Rows (split, covariate, bin_lo, bin_hi, label, windows, episodes, mean, lo, hi): every model's pos@60
    in each covariate bin with at least ``MIN_WINDOWS`` windows from ``MIN_EPISODES`` episodes."""
    n_boot, seed = int(cfg["eval"]["bootstrap"]), cfg["seed"]
    horizon = next(iter(s["position"].values())).shape[1]
    col = reported_horizon(60, horizon) - 1
    rows = []
    for cov, edges in COVARIATES.items():
        bins = np.digitize(s[cov], edges[1:])
        for b in range(len(edges)):
            keep = np.flatnonzero(bins == b)
            eps = s["episode"][keep]
            if len(keep) < MIN_WINDOWS or len(np.unique(eps)) < MIN_EPISODES:
                continue
            draws, inv = episode_resamples(eps, n_boot, seed, ("ood-bin", split, cov, b))
            hi_edge = f"{edges[b + 1]:g}" if b + 1 < len(edges) else "inf"
            for m in MODELS:
                v = s["position"][m][keep, col]
                lo, hi = percentile_interval(boot_episode_mean(v, draws, inv))
                rows.append([split, cov, f"{edges[b]:g}", hi_edge, m, len(keep), len(np.unique(eps)),
                             f"{v.mean():.6f}", f"{lo:.6f}", f"{hi:.6f}"])
    return rows


SUMMARY_COLUMNS = ("split", "label", "statistic", "mean", "lo", "hi", "windows", "episodes")
BIN_COLUMNS = ("split", "covariate", "bin_lo", "bin_hi", "model", "windows", "episodes", "mean", "lo", "hi")


def summarize_ood(cfg: dict, test_data, ablation_errors, summary, bins, log=print, **inputs) -> Path:
    """The OOD splits against the test split: CSV ``summary`` (``SUMMARY_COLUMNS``; split ``test``, ``test:<name>``
    for the test split's windows of the OOD split's families, and ``<name>``) and CSV ``bins``
    (``BIN_COLUMNS``). ``inputs``: ``<model>`` (its test errors), ``data_<name>`` and ``errors_<name>`` of every
    split of ``ood.splits``."""
    names = list(cfg["ood"]["splits"])
    want = {*MODELS, *(f"{k}_{n}" for n in names for k in ("data", "errors"))}
    if set(inputs) != want:
        raise OODError(f"summarize_ood: inputs {sorted(set(inputs) ^ want)} missing or unknown")
    splits = split_errors(cfg, test_data, {m: inputs[m] for m in MODELS}, ablation_errors,
                          {n: (inputs[f"data_{n}"], inputs[f"errors_{n}"]) for n in names})
    rows, bin_rows = _stat_rows("test", splits["test"], cfg), _bin_rows("test", splits["test"], cfg)
    for n in names:
        fams = [FLOW_FAMILIES.index(f) for f in cfg["ood"]["splits"][n]["families"]]
        same = np.flatnonzero(np.isin(splits["test"]["flow_family"], fams))
        if len(np.unique(splits["test"]["episode"][same])) >= 2:
            rows += _stat_rows(f"test:{n}", _subset(splits["test"], same), cfg)
        rows += _stat_rows(n, splits[n], cfg)
        bin_rows += _bin_rows(n, splits[n], cfg)
    write_csv(summary, SUMMARY_COLUMNS, rows)
    write_csv(bins, BIN_COLUMNS, bin_rows)
    for r in rows:
        if r[1] in ("flowmo", "margin", "context_benefit") and r[2] == "pos@60":
            log(f"{r[0]:>18s} {r[1]:>16s} pos@60 {float(r[3]):.3f} [{float(r[4]):.3f}, {float(r[5]):.3f}]")
    return Path(summary)


def read_summary(path) -> list[dict]:
    """The rows of a ``summarize_ood`` summary, checked against its columns."""
    with open(path, newline="") as f:
        rows = list(csv.DictReader(f))
    if not rows or tuple(rows[0]) != SUMMARY_COLUMNS:
        raise OODError(f"{path}: not an OOD summary (columns {tuple(rows[0]) if rows else 'none'})")
    return rows
