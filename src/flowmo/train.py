"""Training of the world models (paper: "Training and Evaluation").

Loss, per window (reductions: sum over the H horizon steps and over
coordinates, mean over the batch):

    L = sum_h [ lambda_p ||p_hat_{t+h} - p_{t+h}||^2 + lambda_theta ||r_hat_{t+h} - r_{t+h}||^2 ]   (h = 1..H)
      + w_current ||y_hat_t - y_t||^2                                  (current-pose reconstruction)
      + w_delta sum_h ||(y_hat_{t+h} - y_hat_{t+h-1}) - (y_{t+h} - y_{t+h-1})||^2   (motion deltas)
      [+ kl_weight KL  for rssm]

with p the normalized position, r = (cos psi, sin psi), y = (p, r),
lambda_p = 1, lambda_theta = 2, w_current = 1, w_delta = 0.5.  AdamW;
the same sampler, budget and split for all four models: the batch of step k
depends only on (seed, training seed, k), never on the model.  A training
seed (``train.seeds``) changes the initialization, the batch order and the
training noise; the data, the window pool and everything after training
(evaluation windows, planning episodes, the planner's sampling) are common to
every seed (``flowmo.seeding.for_train_seed``).

A run checkpoints every ``checkpoint_every`` steps (model, optimizer, torch
RNG state, metrics so far) under a name derived from its configuration; a run
started again resumes from it and ends with the same weights as an
uninterrupted run.  A non-finite loss stops the run naming the step.
"""

from __future__ import annotations

import contextlib
import functools
import math
import sys
import time
from pathlib import Path

import numpy as np
import torch
from tqdm import tqdm

from flowmo.checkpoints import (
    CKPT_FORMAT,
    MODEL_FORMAT,
    VERSION,
    CheckpointError,
    fingerprint,
    load_checkpoint,
    made_with,
    save,
)
from flowmo.data import load_dataset
from flowmo.device import describe_device, resolve_device
from flowmo.errors import FlowmoError
from flowmo.io import write_csv
from flowmo.memory import auto_micro_batch, is_oom
from flowmo.models import MODELS, build, model_section, n_params
from flowmo.seeding import for_train_seed, int_seed_for, rng_for
from flowmo.sim import WORKSPACE
from flowmo.windows import WindowBatcher, draw_pool, window_index

METRIC_FIELDS = ("step", "loss", "rollout", "current", "delta", "kl", "wall_s", "samples_per_s")


class TrainingError(FlowmoError, RuntimeError):
    """Training cannot go on (non-finite loss, bad input)."""


def pose_losses(pred: torch.Tensor, target: torch.Tensor, w: dict) -> dict:
    """The loss terms of the module docstring from (B, H+1, 4) predictions and targets.

    Positions enter the loss in units of ``w["position_scale"]`` metres (``train.loss.position_scale``:
    2.887 m, the positions' standard deviation, in every profile; 10, the workspace's side, would leave them
    as stored; PROTOCOL 10 on what "normalized" may mean), headings as (cos, sin).
    """
    scale = float(w["position_scale"])
    if scale != WORKSPACE:
        f = WORKSPACE / scale
        pred = torch.cat([pred[..., :2] * f, pred[..., 2:]], dim=-1)
        target = torch.cat([target[..., :2] * f, target[..., 2:]], dim=-1)
    err = pred - target
    rollout = (w["position"] * err[:, 1:, :2].pow(2).sum(-1) + w["heading"] * err[:, 1:, 2:].pow(2).sum(-1))
    dpred = pred[:, 1:] - pred[:, :-1]
    dtrue = target[:, 1:] - target[:, :-1]
    return {
        "rollout": rollout.sum(1).mean(),
        "current": err[:, 0].pow(2).sum(-1).mean(),
        "delta": (dpred - dtrue).pow(2).sum(-1).sum(1).mean(),
    }


def total_loss(terms: dict, aux: dict, w: dict) -> torch.Tensor:
    loss = terms["rollout"] + w["current"] * terms["current"] + w["delta"] * terms["delta"]
    if "kl" in aux:
        loss = loss + w["kl"] * aux["kl"]
    return loss


def lr_at(step: int, tc: dict) -> float:
    """The learning rate of training step ``step`` (0-based) from the ``train`` section: a linear warm-up over
    ``warmup`` steps to ``lr``, then ``lr`` (``decay: none``) or a cosine down to 10 % of it at the last step."""
    lr, warmup, steps = float(tc["lr"]), int(tc["warmup"]), int(tc["steps"])
    if step < warmup:
        return lr * (step + 1) / warmup
    if tc["decay"] == "cosine":
        return lr * (0.1 + 0.45 * (1.0 + math.cos(math.pi * (step - warmup) / max(1, steps - 1 - warmup))))
    return lr


@functools.lru_cache(maxsize=2)
def _epoch_permutation(seed: int, epoch: int, n: int, train_seed: int = 0) -> np.ndarray:
    return rng_for(seed, *for_train_seed(train_seed, "train-sampler", epoch)).permutation(n)


def batch_windows(pool: np.ndarray, step: int, batch: int, seed: int, train_seed: int = 0) -> np.ndarray:
    """The windows of training step ``step``: consecutive slices of per-epoch permutations of the pool (under
    training seed ``train_seed``)."""
    pos = step * batch + np.arange(batch)
    epoch, within = pos // len(pool), pos % len(pool)
    out = np.empty((batch, 2), dtype=np.int64)
    for e in np.unique(epoch):  # at most two epochs meet in one batch
        perm = _epoch_permutation(seed, int(e), len(pool), train_seed)
        sel = epoch == e
        out[sel] = pool[perm[within[sel]]]
    return out


def micro_batches(b: dict, size: int):
    """``(rows, part)`` for consecutive slices of ``size`` windows of the batch ``b``, each part holding only
    the distinct frames its windows read (re-indexed); the whole batch as one part when ``size`` covers it."""
    n = len(b["target"])
    if size >= n:
        yield slice(0, n), b
        return
    for lo in range(0, n, size):
        rows = slice(lo, min(lo + size, n))
        used, index = torch.unique(b["index"][rows], return_inverse=True)
        yield rows, {"frames": b["frames"][used], "index": index, "hist_actions": b["hist_actions"][rows],
                     "fut_actions": b["fut_actions"][rows], "target": b["target"][rows]}


def train_step(model, opt, batcher, windows, w, grad_clip, name="model", step=0, micro_batch=0) -> tuple:
    """One AdamW step on a batch of windows; refuses a non-finite loss before touching the weights.

    ``micro_batch`` > 0 splits the batch into micro-batches of that many windows whose gradients accumulate
    before the one optimizer step: the same windows, the loss normalized over the whole batch (each part's
    mean weighed by its share of the windows) and the same random draws (``training_noise``, drawn once for
    the batch), so the step equals the whole batch's up to the order of floating-point sums. Returns the
    loss, its terms and the model's auxiliary terms, over the whole batch.
    """
    b = batcher.batch(windows, model.offsets)
    n = len(windows)
    size = n if micro_batch <= 0 else min(int(micro_batch), n)
    noise = model.training_noise(n, b["fut_actions"].shape[1])
    opt.zero_grad(set_to_none=True)
    parts = []
    for rows, part in micro_batches(b, size):
        pred, aux = model(part["frames"], part["index"], part["hist_actions"], part["fut_actions"],
                          noise=None if noise is None else noise[rows])
        terms = pose_losses(pred, part["target"], w)
        loss = total_loss(terms, aux, w)
        if not torch.isfinite(loss):
            opt.zero_grad(set_to_none=True)
            detail = {k: float(v.detach()) for k, v in terms.items()}
            raise TrainingError(f"{name}: loss is {loss.item()} at step {step} (terms: {detail})")
        share = (rows.stop - rows.start) / n
        (loss if share == 1 else loss * share).backward()
        parts.append((share, loss.detach(), {k: v.detach() for k, v in terms.items()},
                      {k: v.detach() for k, v in aux.items()}))
    if grad_clip > 0:
        torch.nn.utils.clip_grad_norm_(model.parameters(), grad_clip)
    opt.step()
    if len(parts) == 1:
        return parts[0][1:]
    weighed = lambda i, k: sum(p[0] * p[i][k] for p in parts)
    return (sum(p[0] * p[1] for p in parts), {k: weighed(2, k) for k in parts[0][2]},
            {k: weighed(3, k) for k in parts[0][3]})


PRECISIONS = ("fp32", "tf32", "bf16")


def set_precision(precision: str, device: torch.device):
    """The autocast context of a training step for ``train.precision``: fp32 (the paper's: nothing changes),
    tf32 (CUDA matrix products and convolutions in TensorFloat-32; nothing on CPU) or bf16 (the forward
    pass under bfloat16 autocast; the weights, gradients and optimizer stay fp32)."""
    if precision not in PRECISIONS:
        raise TrainingError(f"train.precision must be one of {PRECISIONS}, got {precision!r}")
    if device.type == "cuda":
        torch.backends.cuda.matmul.allow_tf32 = precision == "tf32"
        torch.backends.cudnn.allow_tf32 = precision == "tf32"
    if precision == "bf16":
        return functools.partial(torch.autocast, device_type=device.type, dtype=torch.bfloat16)
    return contextlib.nullcontext


def micro_batch_for(tc: dict, net, size: int, arch: dict, device) -> int:
    """The micro-batch a run starts with: ``train.micro_batch`` N (0: the whole batch), or with ``auto`` the
    largest power-of-two share of the batch whose estimated memory fits the device (``flowmo.memory``)."""
    batch = int(tc["batch"])
    if tc["micro_batch"] != "auto":
        return batch if int(tc["micro_batch"]) <= 0 else min(batch, int(tc["micro_batch"]))
    return auto_micro_batch(batch, len(net.offsets), size, arch["channels"], device)


def fitting_step(net, opt, batcher, windows, tc: dict, name: str, step: int, micro: int, log=print):
    """``train_step`` in micro-batches of ``micro`` windows; with ``train.micro_batch: auto``, a CUDA
    out-of-memory error halves them and retries the step from the same random state. Returns the step's
    result and the micro-batch size that fitted. Any other out-of-memory error (the CPU allocator's too)
    stops, naming the setting."""
    while True:
        cpu_rng = torch.get_rng_state()
        cuda_rng = torch.cuda.get_rng_state(batcher.device) if batcher.device.type == "cuda" else None
        try:
            return train_step(net, opt, batcher, windows, tc["loss"], tc["grad_clip"], name, step, micro), micro
        except RuntimeError as e:  # torch.OutOfMemoryError is one
            if not is_oom(e):
                raise
            opt.zero_grad(set_to_none=True)
            if tc["micro_batch"] != "auto" or micro == 1 or cuda_rng is None:
                raise TrainingError(f"{name}: out of memory at training step {step} with micro-batches of {micro} "
                                    f"windows on {batcher.device}; set train.micro_batch lower (or to auto) or "
                                    f"train.batch smaller") from None
            torch.set_rng_state(cpu_rng)
            torch.cuda.set_rng_state(cuda_rng, batcher.device)
            torch.cuda.empty_cache()
            micro = max(1, micro // 2)
            log(f"{name}: out of CUDA memory at step {step}; micro-batches of {micro} windows from now on")


def model_record(net, name: str, cfg: dict, fp: str, device, train_seed: int = 0) -> dict:
    """The model file's contents: ``net``'s weights after ``cfg``'s ``train.steps``, with what made them."""
    return {"format": MODEL_FORMAT, "version": VERSION, "model": name, **made_with(cfg, name), "fingerprint": fp,
            **({"train_seed": int(train_seed)} if train_seed else {}),
            "step": int(cfg["train"]["steps"]), "n_params": n_params(net), "trained_on": describe_device(device),
            "model_state": {k: v.detach().cpu() for k, v in net.state_dict().items()}}


def train(model: str, cfg: dict, data, model_file, metrics, checkpoints, log=print, every=0, on_step=None,
          train_seed: int = 0) -> dict:
    """Train ``model`` under training seed ``train_seed`` (one of ``train.seeds``) on the training dataset
    ``data``; write ``model_file`` and its ``metrics`` CSV atomically.

    Resume checkpoints go to the folder ``checkpoints``. ``on_step(done, net)``, if given, is called after
    every ``every``-th step and the last (``studies/perception/learning_curves.py`` scores held-out windows there);
    it must leave the network in training mode and the torch generator as it found it.
    """
    name = model  # the model's name; ``net`` is the network
    if name not in MODELS:
        raise TrainingError(f"unknown model {name!r}; expected one of {MODELS}")
    tc, horizon = cfg["train"], int(cfg["windows"]["horizon"])
    ds = load_dataset(data, expect={"split": "train"})
    device = resolve_device(tc["device"], "train.device")
    fp = fingerprint(name, cfg, ds.manifest, train_seed)
    windows = window_index(ds.n_episodes, ds.steps, horizon)
    pool = draw_pool(windows, int(tc["pool"]), cfg["seed"], "train")
    log(f"{name}: {len(windows)} valid training windows ({len(windows) // ds.n_episodes} per episode), "
        f"pool of {len(pool)}; {tc['steps']} steps of batch {tc['batch']} on {device}, "
        f"{torch.get_num_threads()} torch threads")

    if train_seed:
        log(f"{name}: training seed {train_seed}")
    torch.manual_seed(int_seed_for(cfg["seed"], *for_train_seed(train_seed, "init", name)))
    net = build(name, model_section(cfg, name)).to(device)
    log(f"{name}: {n_params(net):,} parameters")
    opt = torch.optim.AdamW(net.parameters(), lr=tc["lr"], weight_decay=tc["weight_decay"])
    torch.manual_seed(int_seed_for(cfg["seed"], *for_train_seed(train_seed, "train-noise", name)))
    ckpt_path = Path(checkpoints) / f"{name}-{fp[:16]}.pt"
    start, rows = 0, []
    if ckpt_path.exists():
        ck = load_checkpoint(ckpt_path, CKPT_FORMAT)
        if ck["fingerprint"] != fp:
            raise CheckpointError(f"{ckpt_path}: its fingerprint does not match this run's configuration")
        net.load_state_dict(ck["model_state"])
        opt.load_state_dict(ck["optim_state"])
        torch.set_rng_state(ck["torch_rng"])
        if device.type == "cuda" and "cuda_rng" in ck:
            torch.cuda.set_rng_state(ck["cuda_rng"], device)
        start, rows = int(ck["step"]), [list(r) for r in ck["metrics"]]
        log(f"{name}: resuming from {ckpt_path} at step {start}")

    batcher = WindowBatcher.for_config(ds, cfg, device)
    net.train()
    t0 = time.perf_counter()
    t_last, n_last = t0, 0
    bar = tqdm(range(start, tc["steps"]), initial=start, total=tc["steps"], desc=f"train {name}",
               mininterval=5.0, file=sys.stderr)
    acc = {"loss": 0.0, "rollout": 0.0, "current": 0.0, "delta": 0.0, "kl": 0.0}
    n_acc = 0
    micro = micro_batch_for(tc, net, int(cfg["render"]["size"]), model_section(cfg, name), device)
    if micro < int(tc["batch"]):
        log(f"{name}: micro-batches of {micro} windows (train.micro_batch: {tc['micro_batch']})")
    precision = set_precision(tc["precision"], device)
    for step in bar:
        for group in opt.param_groups:
            group["lr"] = lr_at(step, tc)
        with precision():
            (loss, terms, aux), micro = fitting_step(net, opt, batcher, batch_windows(pool, step, tc["batch"],
                                                                                      cfg["seed"], train_seed),
                                                     tc, name, step, micro, log)
        for k, v in (("loss", loss), *terms.items(), ("kl", aux.get("kl_raw", torch.zeros(())))):
            acc[k] += float(v.detach())
        n_acc += 1
        done = step + 1
        if done % tc["log_every"] == 0 or done == tc["steps"]:
            now = time.perf_counter()
            rate = (done - start - n_last) * tc["batch"] / max(now - t_last, 1e-9)
            rows.append([done, *(acc[k] / n_acc for k in ("loss", "rollout", "current", "delta", "kl")),
                         round(now - t0, 3), round(rate, 1)])
            bar.set_postfix(loss=f"{acc['loss'] / n_acc:.4f}")
            t_last, n_last = now, done - start
            acc = dict.fromkeys(acc, 0.0)
            n_acc = 0
        if on_step is not None and (done % every == 0 or done == tc["steps"]):
            on_step(done, net)
        if done % tc["checkpoint_every"] == 0 and done < tc["steps"]:
            ck = {"format": CKPT_FORMAT, "version": VERSION, "model": name, "fingerprint": fp, "step": done,
                  "model_state": net.state_dict(), "optim_state": opt.state_dict(),
                  "torch_rng": torch.get_rng_state(), "metrics": rows}
            if device.type == "cuda":
                ck["cuda_rng"] = torch.cuda.get_rng_state(device)
            save(ck, ckpt_path)
    bar.close()
    net.eval()
    save(model_record(net, name, cfg, fp, device, train_seed), Path(model_file))
    write_csv(metrics, METRIC_FIELDS, [[r[0], *(f"{x:.6g}" for x in r[1:6]), r[6], r[7]] for r in rows])
    if ckpt_path.exists():
        ckpt_path.unlink()
    final = rows[-1] if rows else None
    log(f"{name}: done, final loss {final[1]:.5f}" if final else f"{name}: done")
    return {"rows": rows, "fingerprint": fp}


def reference_folder(cfg: dict) -> Path | None:
    """``train.from``'s folder (relative to the checkout where not absolute), or None where the run trains."""
    from flowmo.config import REPO_ROOT

    source = cfg["train"].get("from")
    if not source:
        return None
    path = Path(source)
    return path if path.is_absolute() else REPO_ROOT / path


def install_model(model: str, cfg: dict, model_file, metrics, reference=None, train_seed: int = 0,
                  log=print) -> dict:
    """Install ``model``'s trained file and its metrics from the reference ``train.from`` in place of training:
    ``<reference>/models/<model>.pt`` and ``.metrics.csv``, the model file checked against the sha256 the
    reference's manifest records for it, and against this profile (``load_model``: image size, hull scale,
    windows and architecture, each naming both values; and the training steps). Refuses training seeds other
    than 0 (a reference keeps seed 0's models only). Writes both files atomically with the reference's bytes."""
    import hashlib
    import json

    from flowmo.checkpoints import load_model
    from flowmo.io import atomic_write_bytes

    ref = reference_folder(cfg if reference is None else {"train": {"from": str(reference)}})  # the rule passes it
    if ref is None:
        raise TrainingError("install_model: train.from is null (this run trains its models)")
    if int(train_seed) != 0:
        raise TrainingError(f"train.from: {ref} keeps training seed 0's models only; training seed {train_seed} "
                            f"must be trained (drop it from train.seeds, or train.from)")
    manifest_path = ref / "manifest.json"
    try:
        recorded = json.loads(manifest_path.read_text())["models"]
    except (OSError, ValueError, KeyError, TypeError) as e:
        raise TrainingError(f"train.from: {manifest_path}: no run manifest with its models ({type(e).__name__}: "
                            f"{e})") from None
    entry = next((v for k, v in sorted(recorded.items())
                  if Path(k).name == f"{model}.pt" and Path(k).parent.name == "models"
                  and int(v.get("train_seed", 0)) == 0), None)
    src, src_metrics = ref / "models" / f"{model}.pt", ref / "models" / f"{model}.metrics.csv"
    if entry is None or not entry.get("sha256"):
        raise TrainingError(f"train.from: {manifest_path} records no sha256 of {model}'s model file")
    for path in (src, src_metrics):
        if not path.is_file():
            raise TrainingError(f"train.from: {path}: missing")
    data = src.read_bytes()
    got = hashlib.sha256(data).hexdigest()
    if got != entry["sha256"]:
        raise TrainingError(f"train.from: {src}: sha256 {got}, but {manifest_path} records {entry['sha256']}: "
                            f"the file was changed or damaged")
    try:
        _, obj = load_model(src, model, cfg)
    except CheckpointError as e:
        raise TrainingError(f"train.from: {e} (this profile's models are not the reference's)") from None
    if int(obj["step"]) != int(cfg["train"]["steps"]):
        raise TrainingError(f"train.from: {src}: trained for {obj['step']} steps, but the config says "
                            f"train.steps {cfg['train']['steps']}")
    atomic_write_bytes(model_file, data)
    atomic_write_bytes(metrics, src_metrics.read_bytes())
    log(f"{model}: installed {src} (sha256 {got[:12]}, as {manifest_path} records; {obj['step']} steps, trained "
        f"on {obj.get('trained_on')}) in place of training")
    return {"model": model, "sha256": got, "step": int(obj["step"])}
