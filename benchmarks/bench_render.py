"""By-hand speed benchmark of the clean renderer ``flowmo.render`` (not a test).

Compares frames/s at 160 x 160 (the paper profile) and at ``--size`` of

* flowmo.render, batched and chunked: numpy poses in (numpy out), torch poses in
  (torch out, on --device), one boat and a per-frame mix of both boats;
* the PIL ImageDraw reference: per frame one ``Image.new`` and one unsmoothed
  ``ImageDraw.polygon`` of the same hull, (a) with the vertex pixel coordinates
  precomputed outside the timed loop (draw only), (b) with the pose -> vertex
  transform done per frame in the loop, (c) as (b) plus copying each frame into
  an (N, S, S, 3) uint8 array, i.e. the same output as flowmo.render gives.

Each timing is the best of --repeats runs after --warmup untimed runs; the
median is printed in brackets.  flowmo.render returns a fresh (N, S, S, 3) array
(1.5 GB for 20,000 frames at 160), so its time includes the page faults of new
memory; in a VM that hands freed memory back to the host (free page reporting)
some calls touch memory the host must map again and run many times slower,
which shows in the median.  PIL's loop reuses one cache-resident image.  Example:

    PYTHONPATH=src python benchmarks/bench_render.py --n 20000 --size 64 --threads 2
"""

from __future__ import annotations

import argparse
import functools
import math
import platform
import time

import numpy as np
import torch
from PIL import Image, ImageDraw

from flowmo.render import HULL_COLORS, WATER, WORLD, render
from flowmo.sim.vehicles import BOATS, MORPHOLOGIES


def best_time(fn, repeats: int, warmup: int = 2, sync=None) -> tuple[float, float]:
    """(best, median) seconds of ``fn()`` over ``repeats`` runs after ``warmup`` untimed runs."""
    for _ in range(warmup):
        fn()
    times = []
    for _ in range(repeats):
        if sync:
            sync()
        t0 = time.perf_counter()
        out = fn()
        if sync:
            sync()
        times.append(time.perf_counter() - t0)
        del out
    return min(times), float(np.median(times))


def pil_vertices(poses: np.ndarray, boat: str, size: int) -> list[list[tuple[float, float]]]:
    """Hull vertices of each pose in PIL pixel coordinates (x right, y down; pixel centres at +0.5)."""
    hull = MORPHOLOGIES[boat].hull
    c, s = np.cos(poses[:, 2:3]), np.sin(poses[:, 2:3])
    wx = poses[:, 0:1] + c * hull[:, 0] - s * hull[:, 1]
    wy = poses[:, 1:2] + s * hull[:, 0] + c * hull[:, 1]
    k = size / WORLD
    px, py = (wx * k).tolist(), ((WORLD - wy) * k).tolist()
    return [list(zip(a, b, strict=True)) for a, b in zip(px, py, strict=True)]


def pil_draw_only(verts, size: int, boat: str):
    water, fill = tuple(WATER), tuple(HULL_COLORS[boat])
    for v in verts:
        im = Image.new("RGB", (size, size), water)
        ImageDraw.Draw(im).polygon(v, fill=fill)
    return im


def pil_with_transform(poses_list, size: int, boat: str, into: np.ndarray | None = None):
    hull = MORPHOLOGIES[boat].hull.tolist()
    water, fill = tuple(WATER), tuple(HULL_COLORS[boat])
    k = size / WORLD
    for i, (x, y, psi) in enumerate(poses_list):
        c, s = math.cos(psi), math.sin(psi)
        v = [((x + c * a - s * b) * k, (WORLD - (y + s * a + c * b)) * k) for a, b in hull]
        im = Image.new("RGB", (size, size), water)
        ImageDraw.Draw(im).polygon(v, fill=fill)
        if into is not None:
            into[i] = np.frombuffer(im.tobytes(), dtype=np.uint8).reshape(size, size, 3)
    return into


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000, help="frames per timed call")
    ap.add_argument("--size", type=int, default=64, help="second image size to time (160 is always timed)")
    ap.add_argument("--threads", type=int, default=2, help="torch.set_num_threads")
    ap.add_argument("--repeats", type=int, default=7, help="timed runs per case (best is reported)")
    ap.add_argument("--warmup", type=int, default=2, help="untimed runs per case before timing")
    ap.add_argument("--boat", default="twin", choices=BOATS)
    ap.add_argument("--device", default="cpu", help="device of the torch-in path (cpu, cuda)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    torch.set_num_threads(args.threads)
    device = torch.device(args.device)
    sync = torch.cuda.synchronize if device.type == "cuda" else None
    rng = np.random.default_rng(args.seed)
    n = args.n
    poses = np.c_[rng.uniform(0.0, WORLD, (n, 2)), rng.uniform(-np.pi, np.pi, n)]
    mixed = rng.integers(0, len(BOATS), n)
    poses_t = torch.from_numpy(poses).to(device)
    poses_list = poses.tolist()
    print(f"flowmo.render benchmark: N={n} poses, boat={args.boat}, torch threads={torch.get_num_threads()}, "
          f"torch {torch.__version__}, numpy {np.__version__}, {platform.processor() or platform.machine()}, "
          f"torch-in device={device}")
    print(f"frames/s = N / best of {args.repeats} timed runs (median in brackets)")

    sizes = [160] + ([args.size] if args.size != 160 else [])
    for size in sizes:
        print(f"size {size} x {size}:")
        verts = pil_vertices(poses, args.boat, size)
        out = np.empty((n, size, size, 3), dtype=np.uint8)
        cases = [
            ("flowmo numpy in -> numpy out", functools.partial(render, poses, args.boat, size), None),
            (f"flowmo torch in ({device}) -> torch out", functools.partial(render, poses_t, args.boat, size), sync),
            ("flowmo numpy in, per-frame mixed boats", functools.partial(render, poses, mixed, size), None),
            ("PIL ref: draw only (vertices precomputed)", functools.partial(pil_draw_only, verts, size, args.boat),
             None),
            ("PIL ref: + per-frame vertex transform",
             functools.partial(pil_with_transform, poses_list, size, args.boat), None),
            ("PIL ref: + transform + copy into (N,S,S,3)",
             functools.partial(pil_with_transform, poses_list, size, args.boat, out), None),
        ]
        fps = {}
        for name, fn, fn_sync in cases:
            best, med = best_time(fn, args.repeats, args.warmup, fn_sync)
            fps[name] = n / best
            print(f"  {name:<44s} {n / best:>12,.0f}   ({n / med:,.0f})")
        refs = [name for name, _, _ in cases[3:]]
        for name, _, _ in cases[:2]:
            ratios = ";  ".join(f"{fps[name] / fps[r]:.2f}x {r.removeprefix('PIL ref: ')}" for r in refs)
            print(f"  ratio {name} over PIL ref: {ratios}")

if __name__ == "__main__":
    main()
