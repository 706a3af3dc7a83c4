"""Flow magnitudes against the boats' top speeds (the ratio written into paper/PROTOCOL.md, section 4).

    .venv/bin/python studies/flow_magnitudes/flow_magnitudes.py [--instances 200]

For every family: median and maximum of the peak speed over the workspace and
the median of the workspace-mean speed, over random instances, and the same
as a fraction of each boat's nominal top speed (parameters at the centre of
their config ranges) and worst-case top speed (least thrust, most drag).
"""

import argparse

import numpy as np

from flowmo.config import default_config
from flowmo.seeding import rng_for
from flowmo.sim import BOATS, FLOW_FAMILIES, PARAM_NAMES, make_flow, top_speed


def main():
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--instances", type=int, default=200)
    args = ap.parse_args()
    cfg = default_config()
    ranges = cfg["sim"]["boats"]
    nominal = {b: float(top_speed(b, np.array([np.mean(ranges[b][k]) for k in PARAM_NAMES]))) for b in BOATS}
    worst = {b: float(top_speed(b, np.array([ranges[b][k][0] if k == "thrust" else ranges[b][k][1]
                                             for k in PARAM_NAMES]))) for b in BOATS}
    print("top speed [m/s]: " + ", ".join(f"{b} nominal {nominal[b]:.3f} worst {worst[b]:.3f}" for b in BOATS))
    g = np.stack(np.meshgrid(np.linspace(0, 10, 41), np.linspace(0, 10, 41)), -1)
    print(f"{'family':18s} {'peak med':>9s} {'peak max':>9s} {'mean med':>9s}   peak med / nominal top speed")
    for f in FLOW_FAMILIES:
        sp = [np.linalg.norm(make_flow(f, rng_for(cfg["seed"], "flow-stats", f, k)).velocity(g), axis=-1)
              for k in range(args.instances)]
        peak = np.array([s.max() for s in sp])
        mean = np.array([s.mean() for s in sp])
        ratio = ", ".join(f"{b} {np.median(peak) / nominal[b]:.2f} (max {peak.max() / worst[b]:.2f} of worst)"
                          for b in BOATS)
        print(f"{f:18s} {np.median(peak):9.3f} {peak.max():9.3f} {np.median(mean):9.3f}   {ratio}")


if __name__ == "__main__":
    main()
