"""Where a trained world model's current-pose error comes from (by hand): each loss term's gradient at the
encoder, and the held-out pose error at h = 0 against h = 1.

For every model of a workflow run (``RESULTS/models/<model>.pt``, checked against the profile):

* on ``--batches`` training batches (the training sampler's first ones): each weighted loss term's gradient
  norm over the encoder's parameters (rollout split into its position and heading parts, current, delta,
  and PlaNet/RSSM's KL), its share of the summed squares, and the cosine between the current-pose term's
  gradient and the rollout's: does the rollout pull the encoder away from the current pose?
* on the first ``--windows`` evaluation windows: the mean position [m] and heading [rad] errors at h = 0 (the
  current pose read through the latent) and h = 1.

    .venv/bin/python studies/perception/loss_terms.py results [--profile config/test.yaml] [--batches 8]
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import torch

from flowmo.checkpoints import load_model
from flowmo.data import load_dataset
from flowmo.evaluate import encode_all, eval_windows, heading_error, position_error, rollout_all
from flowmo.models import MODELS
from flowmo.train import batch_windows, pose_losses
from flowmo.windows import WindowBatcher, draw_pool, window_index

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the checkout: the studies' shared helper
from studies.common import load_profiles, profile_option


def term_gradients(net, batcher, windows, w) -> dict:
    """Each weighted loss term's gradient over the encoder's parameters, flattened, for one batch."""
    b = batcher.batch(windows, net.offsets)
    noise = net.training_noise(len(windows), b["fut_actions"].shape[1])
    pred, aux = net(b["frames"], b["index"], b["hist_actions"], b["fut_actions"], noise=noise)
    pos_only = {**w, "heading": 0.0}
    head_only = {**w, "position": 0.0}
    terms = {
        "rollout, position": pose_losses(pred, b["target"], pos_only)["rollout"],
        "rollout, heading": pose_losses(pred, b["target"], head_only)["rollout"],
    }
    full = pose_losses(pred, b["target"], w)
    terms["current"] = w["current"] * full["current"]
    terms["delta"] = w["delta"] * full["delta"]
    if "kl" in aux:
        terms["kl"] = w["kl"] * aux["kl"]
    params = list(net.encoder.parameters())
    out = {}
    for k, t in terms.items():
        g = torch.autograd.grad(t, params, retain_graph=True, allow_unused=True)
        out[k] = torch.cat([(x if x is not None else torch.zeros_like(p)).flatten() for x, p in zip(g, params)])
    return out


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("results", type=Path)
    profile_option(ap)
    ap.add_argument("--batches", type=int, default=8)
    ap.add_argument("--windows", type=int, default=512)
    ap.add_argument("--threads", type=int, default=2)
    args = ap.parse_args()
    torch.set_num_threads(args.threads)
    cfg = load_profiles(args.profile)
    tc, w = cfg["train"], cfg["train"]["loss"]
    train_ds = load_dataset(args.results / "data" / "train", expect={"split": "train"})
    test_ds = load_dataset(args.results / "data" / "test", expect={"split": "test"})
    train_batcher = WindowBatcher.for_config(train_ds, cfg)
    test_batcher = WindowBatcher.for_config(test_ds, cfg)
    windows = window_index(train_ds.n_episodes, train_ds.steps, int(cfg["windows"]["horizon"]))
    pool = draw_pool(windows, min(int(tc["pool"]), len(windows)), cfg["seed"], "train")  # as training draws it
    held_out = eval_windows(test_ds, cfg)[: args.windows]
    for name in MODELS:
        net, meta = load_model(args.results / "models" / f"{name}.pt", name, cfg)
        net.train()
        sums = {}
        for step in range(args.batches):
            torch.manual_seed(step)
            grads = term_gradients(net, train_batcher, batch_windows(pool, step, int(tc["batch"]), cfg["seed"]), w)
            for k, g in grads.items():
                sums[k] = sums.get(k, 0) + g
        total = sum(float((g * g).sum()) for g in sums.values())
        print(f"{name} (trained {meta['step']} steps): encoder gradient of each term, mean over "
              f"{args.batches} batches")
        for k, g in sums.items():
            norm = float(g.norm()) / args.batches
            print(f"  {k:18s} |g| {norm:.4g}  share of squares {100 * float((g * g).sum()) / total:5.1f} %")
        roll = sums["rollout, position"] + sums["rollout, heading"]
        cos = float(torch.nn.functional.cosine_similarity(roll, sums["current"], dim=0))
        print(f"  cosine(rollout, current) {cos:+.3f}")
        net.eval()
        state, fut, target = encode_all(net, test_batcher, held_out, int(cfg["eval"]["batch"]))
        pred = rollout_all(net, state, fut[:, :1], 64)  # h = 0 and h = 1
        for h in (0, 1):
            print(f"  h = {h}: position {position_error(pred[:, h], target[:, h]).mean():.3f} m, "
                  f"heading {heading_error(pred[:, h], target[:, h]).mean():.3f} rad ({len(held_out)} windows)")


if __name__ == "__main__":
    main()
