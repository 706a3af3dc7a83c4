"""By-hand speed benchmark of the clean renderer ``flowmo.render`` (not a test).

Compares frames/s at each of ``--sizes`` (default 32, 64 and 160 = the paper profile) of

* flowmo.render, batched and chunked: numpy poses in (numpy out), torch poses in
  (torch out, on --device), one boat and a per-frame mix of both boats;
* optionally the same three cases of a baseline renderer module loaded from a
  file (``--baseline``, e.g. an older ``render.py`` from git), timed in the same
  run, for before/after numbers taken under the same machine load;
* the PIL ImageDraw reference: per frame one ``Image.new`` and one unsmoothed
  ``ImageDraw.polygon`` of the same hull, (a) with the vertex pixel coordinates
  precomputed outside the timed loop (draw only), (b) with the pose -> vertex
  transform done per frame in the loop, (c) as (b) plus copying each frame into
  a fresh (N, S, S, 3) uint8 array per call, i.e. the same output as
  flowmo.render gives.

Every call that returns frames allocates a fresh output, as a user calls it
(nothing reuses a preallocated output), so its time includes the page faults of
new memory (1.5 GB for 20,000 frames at 160); in a VM that hands freed memory
back to the host (free page reporting) some calls touch memory the host must map
again and run many times slower, which shows in the median.  PIL's loop reuses
one cache-resident image.  Each case gets --warmup untimed runs; then the cases
take turns, --repeats rounds, so load changes hit all of them alike; each timed
call comes right after an untimed call of the same case, since a render that
follows a long single-threaded stretch (PIL's loops) finds torch's worker threads
asleep and runs up to 1.4x slower at 32 px, which would otherwise always fall on
the case after PIL.  Reported: frames/s of the best run (median in brackets).
When --threads equals the cores and another process keeps one of them busy,
each of torch's parallel steps waits for a time slice, and small renders slow
down many times (the header prints the load average): compare numbers from a
quiet machine.  Example (before/after):

    git show HEAD:src/flowmo/render.py > /tmp/render_before.py
    PYTHONPATH=src python benchmarks/bench_render.py --n 4000 --threads 2 --baseline /tmp/render_before.py
"""

from __future__ import annotations

import argparse
import functools
import importlib.util
import math
import os
import platform
import time

import numpy as np
import torch
from PIL import Image, ImageDraw

from flowmo.render import HULL_COLORS, WATER, render
from flowmo.sim import WORKSPACE
from flowmo.sim.vehicles import BOATS, MORPHOLOGIES


def time_cases(cases, repeats: int, warmup: int) -> dict[str, list[float]]:
    """Seconds of each ``(name, fn, sync)`` case's calls: ``warmup`` untimed calls each, then ``repeats`` rounds,
    in which each timed call comes right after an untimed call of the same case."""
    for _, fn, _ in cases:
        for _ in range(warmup):
            fn()
    times = {name: [] for name, _, _ in cases}
    for _ in range(repeats):
        for name, fn, sync in cases:
            fn()  # untimed: the timed call then finds the state its own case leaves, whatever ran before
            if sync:
                sync()
            t0 = time.perf_counter()
            out = fn()
            if sync:
                sync()
            times[name].append(time.perf_counter() - t0)
            del out
    return times


def load_renderer(path: str):
    """The ``render`` function of the renderer module in file ``path``."""
    spec = importlib.util.spec_from_file_location("flowmo_render_baseline", path)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module.render


def pil_vertices(poses: np.ndarray, boat: str, size: int) -> list[list[tuple[float, float]]]:
    """Hull vertices of each pose in PIL pixel coordinates (x right, y down; pixel centres at +0.5)."""
    hull = MORPHOLOGIES[boat].hull
    c, s = np.cos(poses[:, 2:3]), np.sin(poses[:, 2:3])
    wx = poses[:, 0:1] + c * hull[:, 0] - s * hull[:, 1]
    wy = poses[:, 1:2] + s * hull[:, 0] + c * hull[:, 1]
    k = size / WORKSPACE
    px, py = (wx * k).tolist(), ((WORKSPACE - wy) * k).tolist()
    return [list(zip(a, b, strict=True)) for a, b in zip(px, py, strict=True)]


def pil_draw_only(verts, size: int, boat: str):
    water, fill = tuple(WATER), tuple(HULL_COLORS[boat])
    for v in verts:
        im = Image.new("RGB", (size, size), water)
        ImageDraw.Draw(im).polygon(v, fill=fill)
    return im


def pil_with_transform(poses_list, size: int, boat: str, fresh_out: bool = False):
    into = np.empty((len(poses_list), size, size, 3), dtype=np.uint8) if fresh_out else None
    hull = MORPHOLOGIES[boat].hull.tolist()
    water, fill = tuple(WATER), tuple(HULL_COLORS[boat])
    k = size / WORKSPACE
    for i, (x, y, psi) in enumerate(poses_list):
        c, s = math.cos(psi), math.sin(psi)
        v = [((x + c * a - s * b) * k, (WORKSPACE - (y + s * a + c * b)) * k) for a, b in hull]
        im = Image.new("RGB", (size, size), water)
        ImageDraw.Draw(im).polygon(v, fill=fill)
        if into is not None:
            into[i] = np.frombuffer(im.tobytes(), dtype=np.uint8).reshape(size, size, 3)
    return into


def main(argv=None) -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--n", type=int, default=20000, help="frames per timed call")
    ap.add_argument("--sizes", type=int, nargs="+", default=[32, 64, 160], help="image sizes to time")
    ap.add_argument("--threads", type=int, default=2, help="torch.set_num_threads")
    ap.add_argument("--repeats", type=int, default=7, help="timed runs per case (best is reported)")
    ap.add_argument("--warmup", type=int, default=2, help="untimed runs per case before timing")
    ap.add_argument("--boat", default="twin", choices=BOATS)
    ap.add_argument("--device", default="cpu", help="device of the torch-in path (cpu, cuda)")
    ap.add_argument("--baseline", default=None, help="file of a renderer module to time alongside (before/after)")
    ap.add_argument("--seed", type=int, default=0)
    args = ap.parse_args(argv)

    torch.set_num_threads(args.threads)
    device = torch.device(args.device)
    sync = torch.cuda.synchronize if device.type == "cuda" else None
    rng = np.random.default_rng(args.seed)
    n = args.n
    poses = np.c_[rng.uniform(0.0, WORKSPACE, (n, 2)), rng.uniform(-np.pi, np.pi, n)]
    mixed = rng.integers(0, len(BOATS), n)
    poses_t = torch.from_numpy(poses).to(device)
    poses_list = poses.tolist()
    renderers = [("flowmo", render)]
    if args.baseline:
        renderers.append(("baseline", load_renderer(args.baseline)))
    print(f"flowmo.render benchmark: N={n} poses, boat={args.boat}, torch threads={torch.get_num_threads()}, "
          f"torch {torch.__version__}, numpy {np.__version__}, {platform.processor() or platform.machine()}, "
          f"torch-in device={device}" + (f", baseline={args.baseline}" if args.baseline else ""))
    print(f"frames/s = N / best of {args.repeats} timed runs (median in brackets); a fresh output per call; "
          f"load average {os.getloadavg()[0]:.2f} on {os.cpu_count()} CPUs at the start (others' work skews times)")

    for size in args.sizes:
        print(f"size {size} x {size}:")
        verts = pil_vertices(poses, args.boat, size)
        cases, ours = [], []
        for tag, fn in renderers:
            mine = [
                (f"{tag} numpy in -> numpy out", functools.partial(fn, poses, args.boat, size), None),
                (f"{tag} torch in ({device}) -> torch out", functools.partial(fn, poses_t, args.boat, size), sync),
                (f"{tag} numpy in, per-frame mixed boats", functools.partial(fn, poses, mixed, size), None),
            ]
            cases += mine
            ours.append([name for name, _, _ in mine])
        refs = [
            ("PIL ref: draw only (vertices precomputed)", functools.partial(pil_draw_only, verts, size, args.boat),
             None),
            ("PIL ref: + per-frame vertex transform",
             functools.partial(pil_with_transform, poses_list, size, args.boat), None),
            ("PIL ref: + transform + copy into (N,S,S,3)",
             functools.partial(pil_with_transform, poses_list, size, args.boat, True), None),
        ]
        cases += refs
        times = time_cases(cases, args.repeats, args.warmup)
        fps = {name: n / min(t) for name, t in times.items()}
        for name, _, _ in cases:
            print(f"  {name:<46s} {fps[name]:>12,.0f}   ({n / float(np.median(times[name])):,.0f})")
        for name in ours[0]:
            ratios = ";  ".join(f"{fps[name] / fps[r]:.2f}x {r.removeprefix('PIL ref: ')}" for r, _, _ in refs)
            print(f"  ratio {name} over PIL ref: {ratios}")
        if len(ours) > 1:
            pairs = zip(*ours, strict=True)
            ratios = ";  ".join(f"{fps[a] / fps[b]:.2f}x {a.removeprefix('flowmo ')}" for a, b in pairs)
            print(f"  ratio flowmo over baseline: {ratios}")


if __name__ == "__main__":
    main()
