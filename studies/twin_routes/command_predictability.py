"""How predictable the training data's next commands are from its past ones, per mode and boat (by hand).

A world model given a history and the next commands can lean on the history instead of the commands when the
commands follow from it. This measures how far they do in the training split as the profile generates it
(``flowmo.data.build_episodes``, no rendering): a ridge regression of the next ``--future`` commands on the
previous ``--past`` ones, at every ``--stride``-th step of each episode, fitted on the even episodes and
scored on the odd ones (R^2 = 1 - residual / total sum of squares about the fit episodes' mean), per (boat,
mode) and pooled over every mode of a boat. A data candidate that makes the commands less predictable lowers
it; the modes' shares set the pooled value as a mixture of the per-mode ones.

    .venv/bin/python studies/twin_routes/command_predictability.py
    .venv/bin/python studies/twin_routes/command_predictability.py --profile my_modes.yaml
"""

from __future__ import annotations

import argparse
import sys
from pathlib import Path

import numpy as np

from flowmo.data import build_episodes
from flowmo.names import BOATS
from flowmo.sim.episodes import MODES

sys.path.insert(0, str(Path(__file__).resolve().parents[2]))  # the checkout: the studies' shared helper
from studies.common import load_profiles, profile_option


def windows(actions: np.ndarray, past: int, future: int, stride: int) -> tuple[np.ndarray, np.ndarray]:
    """(N, past*3) histories and (N, future*3) next commands of the episodes ``actions`` (E, T, 3)."""
    T = actions.shape[1]
    starts = np.arange(past, T - future + 1, stride)
    x = np.stack([actions[:, t - past:t].reshape(len(actions), -1) for t in starts], axis=1)
    y = np.stack([actions[:, t:t + future].reshape(len(actions), -1) for t in starts], axis=1)
    return x.reshape(-1, x.shape[-1]), y.reshape(-1, y.shape[-1])


def ridge_r2(fit: tuple, score: tuple, penalty: float) -> float:
    """R^2 on ``score`` of the ridge fit (with intercept) on ``fit``; each a pair (x, y). NaN where the scored
    commands do not vary (passive drift's are all zero)."""
    (x, y), (xs, ys) = fit, score
    mx, my = x.mean(axis=0), y.mean(axis=0)
    xc = x - mx
    w = np.linalg.solve(xc.T @ xc + penalty * np.eye(x.shape[1]), xc.T @ (y - my))
    resid = ys - (my + (xs - mx) @ w)
    total = ys - my
    ss = (total ** 2).sum()
    return float(1.0 - (resid ** 2).sum() / ss) if ss > 1e-9 * total.size else float("nan")


def measure(cfg: dict, past: int, future: int, stride: int, penalty: float) -> list[tuple]:
    cols, _ = build_episodes(cfg, "train")
    actions, boat, mode = cols["actions"], cols["boat"], cols["mode"]
    even = np.arange(len(actions)) % 2 == 0
    rows = []
    for b, name in enumerate(BOATS):
        for m in [None, *range(len(MODES))]:
            sel = (boat == b) & (True if m is None else mode == m)
            fit, score = actions[sel & even], actions[sel & ~even]
            label = "all modes" if m is None else MODES[m]
            if len(fit) < 2 or len(score) < 1:
                rows.append((name, label, int(sel.sum()), float("nan")))
                continue
            r2 = ridge_r2(windows(fit, past, future, stride), windows(score, past, future, stride), penalty)
            rows.append((name, label, int(sel.sum()), r2))
    return rows


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    profile_option(ap)
    ap.add_argument("--past", type=int, default=32, help="history of commands [steps] (the model's history)")
    ap.add_argument("--future", type=int, default=20, help="next commands predicted [steps]")
    ap.add_argument("--stride", type=int, default=10, help="steps between windows of an episode")
    ap.add_argument("--penalty", type=float, default=1.0, help="ridge penalty")
    args = ap.parse_args()
    cfg = load_profiles(args.profile)
    print(f"next {args.future} commands from the previous {args.past}, R^2 on the odd episodes of the training "
          f"split ({cfg['data']['train_episodes']} episodes; modes {cfg['data']['modes']})")
    print("| boat | mode | episodes | R^2 |\n|---|---|---|---|")
    for name, label, n, r2 in measure(cfg, args.past, args.future, args.stride, args.penalty):
        print(f"| {name} | {label} | {n} | {'no variance' if np.isnan(r2) else f'{r2:.2f}'} |")


if __name__ == "__main__":
    main()
