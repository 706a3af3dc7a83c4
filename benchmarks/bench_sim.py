"""Simulator speed: batched vehicle-steps/s against a plain per-vehicle Python loop of the same model.

    python benchmarks/bench_sim.py [--vehicles 8192] [--steps 50] [--loop-vehicles 40]
    python benchmarks/bench_sim.py --dataset          # also time the paper-profile dataset (train + test)

The loop reference integrates the same equations (flowmo.sim.dynamics) with
the same RK4 substeps, one vehicle and one step at a time in scalar Python
(``math``), evaluating the same flow-family field at one point per stage; its
states are checked against the batched simulator's.
"""

import argparse
import math
import sys
import time
from pathlib import Path

import numpy as np

from flowmo.config import REPO_ROOT, load
from flowmo.sim import BOATS, FLOW_FAMILIES, MORPHOLOGIES, PARAM_NAMES, Dynamics, make_flow, sample_vehicle
from flowmo.sim.flows import FAMILIES, prepare

sys.path.insert(0, str(Path(__file__).parent))
from baseline import best_of  # noqa: E402


def loop_rollout(boat, params, flow, s0, actions, dt, substeps):
    """Scalar per-vehicle reference of the same model (no wall contact: start away from it)."""
    p = dict(zip(PARAM_NAMES, map(float, params)))
    B = MORPHOLOGIES[boat].B.tolist()
    act = MORPHOLOGIES[boat].active.tolist()
    field, fp = FAMILIES[flow.family].field, prepare(flow.params)
    m, iz, tau, thr = p["mass"], p["inertia"], p["tau"], p["thrust"]

    def deriv(s, F):
        x, y, psi, u, v, r, f1, f2, f3 = s
        c, sn = math.cos(psi), math.sin(psi)
        if flow.family == "none":
            wx = wy = 0.0
        else:
            wx, wy = field(fp, np.float64(x), np.float64(y))
            wx, wy = float(wx), float(wy)
        ur = u - (wx * c + wy * sn)
        vr = v - (wy * c - wx * sn)
        X = B[0][0] * f1 + B[0][1] * f2 + B[0][2] * f3 - (p["X_u"] + p["X_uu"] * abs(ur)) * ur
        Y = B[1][0] * f1 + B[1][1] * f2 + B[1][2] * f3 - (p["Y_v"] + p["Y_vv"] * abs(vr)) * vr
        N = B[2][0] * f1 + B[2][1] * f2 + B[2][2] * f3 - (p["N_r"] + p["N_rr"] * abs(r)) * r
        return [u * c - v * sn, u * sn + v * c, r, X / m + v * r, Y / m - u * r, N / iz,
                (F[0] - f1) / tau, (F[1] - f2) / tau, (F[2] - f3) / tau]

    h = dt / substeps
    s = list(map(float, s0))
    out = [s]
    for a in actions:
        F = [max(-1.0, min(1.0, float(ai))) * thr * ac for ai, ac in zip(a, act)]
        for _ in range(substeps):
            k1 = deriv(s, F)
            k2 = deriv([si + 0.5 * h * ki for si, ki in zip(s, k1)], F)
            k3 = deriv([si + 0.5 * h * ki for si, ki in zip(s, k2)], F)
            k4 = deriv([si + h * ki for si, ki in zip(s, k3)], F)
            s = [si + h / 6.0 * (a1 + 2.0 * (a2 + a3) + a4) for si, a1, a2, a3, a4 in zip(s, k1, k2, k3, k4)]
        out.append(s)
    return np.array(out)


def problem(n, steps, seed=0):
    rng = np.random.default_rng(seed)
    boats = [BOATS[i % 2] for i in range(n)]
    params = np.stack([sample_vehicle(b, rng).values for b in boats])
    flows = [make_flow(FLOW_FAMILIES[i % 10], rng) for i in range(n)]
    s0 = np.zeros((n, 9))
    s0[:, :2] = rng.uniform(4.0, 6.0, (n, 2))
    s0[:, 2] = rng.uniform(-np.pi, np.pi, n)
    actions = rng.uniform(-1, 1, (n, steps, 3)) * 0.3  # gentle, so that no vehicle reaches the wall
    return boats, params, flows, s0, actions


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--vehicles", type=int, default=8192)
    ap.add_argument("--steps", type=int, default=50)
    ap.add_argument("--loop-vehicles", type=int, default=40)
    ap.add_argument("--repeats", type=int, default=3)
    ap.add_argument("--dataset", action="store_true", help="also time the paper-profile dataset generation")
    args = ap.parse_args()
    cfg = load([REPO_ROOT / "config/config.yaml"])
    dt, sub = cfg["sim"]["dt"], cfg["sim"]["substeps"]
    print(f"dt {dt} s, {sub} RK4 substeps per step")

    boats, params, flows, s0, actions = problem(args.vehicles, args.steps)
    dyn = Dynamics(boats, params, flows, dt, sub)
    batched = dyn.rollout(s0, actions)
    best = best_of(lambda: dyn.rollout(s0, actions), args.repeats, warmup=False)
    rate_b = args.vehicles * args.steps / best
    print(f"batched : {args.vehicles} vehicles x {args.steps} steps in {best:.3f} s = {rate_b:,.0f} vehicle-steps/s")

    k = args.loop_vehicles
    t = time.perf_counter()
    ref = [loop_rollout(boats[i], params[i], flows[i], s0[i], actions[i], dt, sub) for i in range(k)]
    t_loop = time.perf_counter() - t
    rate_l = k * args.steps / t_loop
    err = max(np.abs(r - batched[i]).max() for i, r in enumerate(ref))
    print(f"loop    : {k} vehicles x {args.steps} steps in {t_loop:.3f} s = {rate_l:,.0f} vehicle-steps/s "
          f"(max |state difference| to batched {err:.1e})")
    print(f"speed-up: {rate_b / rate_l:.1f}x (target >= 50x)")

    if args.dataset:
        from flowmo.data import build_episodes

        paper = load([REPO_ROOT / "config/config.yaml", REPO_ROOT / "config/paper.yaml"])
        t = time.perf_counter()
        for split in ("train", "test"):
            build_episodes(paper, split)
        print(f"paper-profile dataset (train + test, sampling and simulation): {time.perf_counter() - t:.2f} s "
              "(target <= 10 s)")


if __name__ == "__main__":
    main()
