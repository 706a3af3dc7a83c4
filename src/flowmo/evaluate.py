"""Open-loop prediction evaluation and prediction-time context ablations (paper: "Training and Evaluation", "Results").

* Windows: ``eval.windows`` held-out windows drawn once from the *test*
  episodes (``draw_pool(..., "eval")``), the same for every model and context.
* Metrics per horizon h = 1..H: position error ||p_hat - p|| in workspace
  units (metres: normalized positions times 10) and heading error, the
  absolute wrapped angle between the predicted heading atan2(sin_hat,
  cos_hat) (the (cos, sin) output normalized by taking its angle) and the
  target heading, in radians.
* Uncertainty: a 95 % percentile bootstrap over *episodes* (windows of one
  episode are resampled together), ``eval.bootstrap`` resamples.
* Context ablation (FlowMo-WM): inferred c_t, zero c_t = 0, and shuffled
  c_t taken from window perm[i], perm a seeded derangement (one random cycle
  through all evaluation windows, so no window keeps its own context).
* Per-window errors: each job also writes every window's errors at every
  horizon (``errors`` .npz: ``{label}/position``, ``{label}/heading``, (N, H),
  and ``episode``, (N,)), for the claims check's paired bootstrap: every model
  and context meets the same windows, in the same order.

All inference runs under ``torch.no_grad()`` in eval mode, in chunks of
``eval.batch`` windows whose frames are rendered once each.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import torch

from flowmo.checkpoints import load_model
from flowmo.data import load_dataset
from flowmo.device import resolve_device
from flowmo.errors import FlowmoError
from flowmo.io import atomic_write_bytes, npz_bytes, write_csv
from flowmo.memory import in_chunks
from flowmo.names import CONTEXTS, MODELS, reported_horizon
from flowmo.seeding import rng_for
from flowmo.sim import WORKSPACE
from flowmo.stats import boot_episode_mean, episode_resamples, percentile_interval
from flowmo.windows import WindowBatcher, draw_pool, window_index

SUMMARY = (("position", 20), ("position", 60), ("heading", 60))
COLUMNS = ("h", "metric", "mean", "lo", "hi")


class EvaluationError(FlowmoError, ValueError):
    """Evaluation inputs that are not what they should be."""


def eval_windows(test_ds, cfg: dict) -> np.ndarray:
    """The evaluation windows: drawn from the test split only, identical for every model."""
    if test_ds.manifest["split"] != "test":
        raise EvaluationError(f"evaluation windows must come from the test split, got {test_ds.manifest['split']!r}")
    all_w = window_index(test_ds.n_episodes, test_ds.steps, cfg["windows"]["horizon"])
    return draw_pool(all_w, min(int(cfg["eval"]["windows"]), len(all_w)), cfg["seed"], "eval")


def derangement(n: int, seed: int) -> np.ndarray:
    """A seeded permutation with no fixed point: one random cycle through all n items (n >= 2)."""
    if n < 2:
        raise EvaluationError("a derangement needs at least two items")
    sigma = rng_for(seed, "derangement", n).permutation(n)
    perm = np.empty(n, dtype=np.int64)
    perm[sigma] = np.roll(sigma, -1)
    return perm


def position_error(pred: np.ndarray, target: np.ndarray) -> np.ndarray:
    """||p_hat - p|| in workspace units from normalized poses (..., 4)."""
    return np.linalg.norm(pred[..., :2] - target[..., :2], axis=-1) * WORKSPACE


def heading_error(pred: np.ndarray, target: np.ndarray) -> np.ndarray:
    """Absolute wrapped angle [rad] between predicted and target headings of poses (..., 4)."""
    d = np.arctan2(pred[..., 3], pred[..., 2]) - np.arctan2(target[..., 3], target[..., 2])
    return np.abs(np.angle(np.exp(1j * d)))


def bootstrap(values: np.ndarray, episodes: np.ndarray, n_boot: int, seed: int, name: str):
    """Mean over windows and its 95 % bootstrap interval over episodes: (mean, lo, hi), each (H,).

    ``values`` (N, H) per window, ``episodes`` (N,) the window's episode: windows of one episode are
    resampled together (``flowmo.stats.episode_resamples``).
    """
    lo, hi = percentile_interval(boot_episode_mean(values, *episode_resamples(episodes, n_boot, seed, name)))
    return values.mean(axis=0), lo, hi


def _cat(parts):
    if isinstance(parts[0], tuple):
        return tuple(torch.cat(p) for p in zip(*parts))
    return torch.cat(parts)


def encode_all(model, batcher, windows, chunk: int, stage: str = "evaluation"):
    """Latent states, future actions and targets (float64 numpy) of all windows, assembled once.

    Chunk by chunk (``eval.batch`` windows, fewer after an out-of-memory error); each chunk renders its
    distinct frames once.
    """
    def part(sl):
        b = batcher.batch(windows[sl], model.offsets)
        return model.encode(b["frames"], b["index"], b["hist_actions"]), b["fut_actions"], \
            b["target"].double().cpu().numpy()

    with torch.no_grad():
        parts = in_chunks(part, len(windows), chunk, f"{stage} (encoding windows)", "eval.batch")[0]
    states, futs, targets = zip(*parts)
    return _cat(list(states)), torch.cat(futs), np.concatenate(targets)


def rollout_all(model, state, fut_actions, chunk: int, context="inferred", perm=None,
                stage: str = "evaluation") -> np.ndarray:
    """Predicted poses (N, H+1, 4) as float64 numpy, chunk by chunk (fewer after an out-of-memory error)."""
    if context == "shuffled":
        z, c = state
        state, context = (z, c[torch.as_tensor(perm)]), "inferred"  # the whole set's derangement

    def part(sl):
        sub = tuple(s[sl] for s in state) if isinstance(state, tuple) else state[sl]
        return model.rollout(sub, fut_actions[sl], context=context)[0].double().cpu().numpy()

    with torch.no_grad():
        return np.concatenate(in_chunks(part, len(fut_actions), chunk, f"{stage} (rollouts)", "eval.batch")[0])


METRICS = (("position", position_error), ("heading", heading_error))


def window_errors(label: str, pred, target) -> dict[str, np.ndarray]:
    """{"label/metric": (N, H) error of every window at every horizon h = 1..H}."""
    return {f"{label}/{metric}": fn(pred[:, 1:], target[:, 1:]) for metric, fn in METRICS}


def metric_rows(label: str, errors: dict, episodes, cfg, name: str) -> list[list]:
    """Rows (label, h, metric, mean, lo, hi) of position and heading error at every horizon h = 1..H, from
    ``window_errors``."""
    rows = []
    for metric, _ in METRICS:
        err = errors[f"{label}/{metric}"]
        mean, lo, hi = bootstrap(err, episodes, int(cfg["eval"]["bootstrap"]), cfg["seed"], f"{name}/{metric}")
        rows += [[label, h + 1, metric, f"{mean[h]:.6f}", f"{lo[h]:.6f}", f"{hi[h]:.6f}"] for h in range(len(mean))]
    return rows


def write_errors(path, errors: dict, episodes) -> None:
    """The per-window errors and each window's test episode, as one deterministic .npz."""
    atomic_write_bytes(path, npz_bytes({**errors, "episode": np.asarray(episodes, dtype=np.int64)}))


def read_errors(path, labels) -> dict[str, np.ndarray]:
    """The arrays of an ``errors`` file, checked to hold each of ``labels``' metrics for the same windows."""
    try:
        with np.load(path) as z:
            arrays = {k: z[k] for k in z.files}
    except Exception as e:  # a damaged zip raises several types
        raise EvaluationError(f"{path}: unreadable per-window errors ({type(e).__name__}: {e})") from None
    want = ["episode", *(f"{label}/{m}" for label in labels for m, _ in METRICS)]
    missing = [k for k in want if k not in arrays]
    if missing:
        raise EvaluationError(f"{path}: per-window errors lack {missing}")
    n = len(arrays["episode"])
    bad = [k for k in want[1:] if arrays[k].ndim != 2 or len(arrays[k]) != n or not np.isfinite(arrays[k]).all()]
    if bad:
        raise EvaluationError(f"{path}: per-window errors {bad} are not finite ({n}, H) arrays")
    return arrays


def eval_setup(cfg: dict, data):
    """What every evaluation on the test split starts from: the test dataset, the batcher on ``train.device``
    and the evaluation windows (loaded once per job, whatever the number of models)."""
    ds = load_dataset(data, expect={"split": "test"})
    batcher = WindowBatcher.for_config(ds, cfg, resolve_device(cfg["train"]["device"], "train.device"))
    return ds, batcher, eval_windows(ds, cfg)


def eval_model(cfg: dict, model: str, model_file, batcher):
    """The trained ``model`` from ``model_file``, checked against ``cfg``, on the batcher's device."""
    return load_model(model_file, expect_model=model, cfg=cfg, device=batcher.device)[0]


def evaluate_model(model: str, cfg: dict, model_file, data, prediction, errors=None, log=print) -> Path:
    """Per-horizon prediction metrics of one model on the test split ``data``: CSV ``prediction``
    (model, h, metric, mean, lo, hi), and each window's errors in ``errors`` (.npz, if given)."""
    _, batcher, windows = eval_setup(cfg, data)
    net = eval_model(cfg, model, model_file, batcher)
    chunk = int(cfg["eval"]["batch"])
    state, fut, target = encode_all(net, batcher, windows, chunk)
    err = window_errors(model, rollout_all(net, state, fut, chunk), target)
    rows = metric_rows(model, err, windows[:, 0], cfg, model)
    write_csv(prediction, ("model", *COLUMNS), rows)
    if errors is not None:
        write_errors(errors, err, windows[:, 0])
    log(f"{model}: {len(windows)} test windows from {len(np.unique(windows[:, 0]))} episodes; "
        + ", ".join(f"{m}@{h} {v:.3f}" for (m, h), v in zip(SUMMARY, summary_values(rows))))
    return Path(prediction)




def ablation(cfg: dict, model_file, data, table, errors=None, log=print) -> Path:
    """FlowMo-WM with inferred, zero and shuffled context on the same windows: CSV ``table``
    (context, h, metric, mean, lo, hi), and each window's errors in ``errors`` (.npz, if given)."""
    _, batcher, windows = eval_setup(cfg, data)
    net = eval_model(cfg, "flowmo", model_file, batcher)
    rows, err = context_ablation(net, batcher, windows, cfg, log)
    write_csv(table, ("context", *COLUMNS), rows)
    if errors is not None:
        write_errors(errors, err, windows[:, 0])
    return Path(table)


def context_ablation(net, batcher, windows, cfg: dict, log=print) -> tuple[list[list], dict]:
    """Metric rows and per-window errors of ``net`` with inferred, zero and shuffled context
    (``derangement``) on ``windows``."""
    chunk = int(cfg["eval"]["batch"])
    state, fut, target = encode_all(net, batcher, windows, chunk)
    perm = derangement(len(windows), cfg["seed"])
    rows, errors = [], {}
    for context in CONTEXTS:
        err = window_errors(context, rollout_all(net, state, fut, chunk, context, perm), target)
        new = metric_rows(context, err, windows[:, 0], cfg, "ablation")
        rows += new
        errors.update(err)
        log(f"context {context}: " + ", ".join(f"{m}@{h} {v:.3f}" for (m, h), v in zip(SUMMARY, summary_values(new))))
    return rows, errors


def summary_values(rows) -> list[float]:
    """pos@20, pos@60 and heading@60 (``reported_horizon``: the last step of a shorter rollout) from metric
    rows (label, h, metric, mean, ...)."""
    means = {(metric, int(h)): float(mean) for _, h, metric, mean, *_ in rows}
    horizon = max(h for _, h in means)
    return [means[(m, reported_horizon(h, horizon))] for m, h in SUMMARY]


def gather_prediction(*predictions, table, summary) -> None:
    """All models' per-horizon rows in one CSV ``table``, and the ``summary`` (model, pos@20, pos@60,
    heading@60)."""
    import csv

    rows, summaries = [], []
    for path in predictions:
        with open(path, newline="") as f:
            got = list(csv.reader(f))
        if not got or tuple(got[0]) != ("model", *COLUMNS) or len(got) < 2:
            raise EvaluationError(f"{path}: not a prediction CSV (header {got[:1]})")
        name = got[1][0]
        if name not in MODELS:
            raise EvaluationError(f"{path}: unknown model {name!r}")
        rows += got[1:]
        summaries.append([name, *(f"{v:.6f}" for v in summary_values(got[1:]))])
    write_csv(table, ("model", *COLUMNS), rows)
    write_csv(summary, ("model", "pos@20", "pos@60", "heading@60"), summaries)
