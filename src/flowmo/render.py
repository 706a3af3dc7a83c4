"""Clean, anti-aliased renderer of the boat observations (the world model's pixels).

Paper: "Environment, Vehicles, and Tasks" (observations).

``render(poses, boat, size, hull_scale)`` draws each pose as one frame that holds only

* a plain water background (the constant colour ``WATER``),
* the boat's hull polygon (``MORPHOLOGIES[boat].hull``, drawn ``hull_scale`` times
  its size about the boat's centre) filled with the boat's colour ``HULL_COLORS[boat]``, and
* a heading mark: the part of the hull with body x > ``bow_cut`` (scaled alike)
  painted in ``MARK_COLOR``, so that the heading is unambiguous.

Nothing else is drawn (no flow, goals, trails or velocities), and nothing but the
pose, the boat, the image size and the hull's drawn scale enters a frame.  The
scale changes only the picture: the physics and the states keep the true hull.
``hull_scale_for(cfg["render"])`` reads the config's ``render.hull_scale``, where
``auto`` draws the hull with as many pixels as it has at the paper's 160 px
(``PAPER_IMAGE_SIZE / size`` times its size).  Figures that need more use
``flowmo.figures.overlay`` on top; that never feeds a model.

Conventions
-----------
* A pose is (x, y, psi): world position in the workspace [0, 10] x [0, 10] metres
  and yaw psi counter-clockwise from +x [rad].  A body point (bx, by) lies at
  (x + bx cos psi - by sin psi, y + bx sin psi + by cos psi).
* Images are (size, size, 3) uint8 RGB, row-major with row 0 at the top (y = 10):
  pixel (row i, column j) has its centre at world
  x = (j + 0.5) * 10 / size,  y = 10 - (i + 0.5) * 10 / size.
  Column j grows with x, row i shrinks with y, so ``imshow(frame, origin="upper",
  extent=(0, 10, 0, 10))`` shows a frame in world coordinates.
* Anti-aliasing is analytic coverage: per pixel centre, sd = the signed distance
  to the convex hull in pixels, taken as the largest edge-normal distance over the
  edges, and coverage = clamp(0.5 - sd, 0, 1); the mark's coverage is the same for
  the hull cut by the half-plane body x > bow_cut.  A pixel's colour is
  WATER (1 - c_hull) + HULL (c_hull - c_mark) + MARK c_mark, rounded half up.
  A sub-pixel move of the boat changes the edge pixels' values.
* Deterministic: a frame depends only on its own pose, boat and size, never on
  the rest of the batch, and numpy and torch (CPU) inputs give the same bytes.

Speed: the output is one fresh contiguous array (a large CPU one on transparent
huge pages: touching new memory then costs one page fault per 2 MiB instead of
one per 4 KiB), filled with the background in one large copy per chunk of
frames; the coverage is computed only in a fixed P x P pixel patch around each
boat (P from the boat's radius plus the anti-aliasing margin; the patch is
clamped inside the image, so it never writes out of bounds), with each edge's
distance split into a column term (n_x X - d), (E, 1, P, n), and a row term
(n_y Y), (E, P, 1, n), for all n frames of one boat in the chunk at once (at
most two groups).  The frames are the last axis of every per-pixel array, the
patches' bytes (P, P, 3, n) included, so each elementwise step is one long
contiguous loop over the frames however small the patch (4 x 4 pixels at
32 px).  Each group's patches are then written into the chunk's flat output
with one ``scatter_`` of their bytes (unique indices: well defined, the same on
every device).  No Python loop runs over frames.  All per-pixel arithmetic is elementwise float32
(trigonometry in float64), so a frame's bytes do not depend on its place in the
batch.
"""

from __future__ import annotations

import functools
import math
import mmap
from collections.abc import Sequence

import numpy as np
import torch

from flowmo.paper.values import PROTOCOL
from flowmo.sim.dynamics import WORKSPACE
from flowmo.sim.vehicles import BOATS, MORPHOLOGIES

#: Water background colour (RGB).
WATER = (28, 72, 118)
#: Hull colour of each boat (RGB): off-white twin, amber triangle.
HULL_COLORS = {"twin": (236, 236, 226), "triangle": (236, 190, 44)}
#: Heading-mark colour (RGB), red: the bow beyond ``bow_cut``.  (Channels it shares with a hull colour
#: cost nothing to composite.)
MARK_COLOR = (236, 34, 44)
#: Frames drawn together: about CHUNK_BYTES of output per chunk, within [CHUNK_MIN, CHUNK_MAX] frames
#: (CPU; CUDA takes CHUNK_CUDA).  Bounds the patch arithmetic's memory and keeps the chunk's output in cache.
CHUNK_BYTES = 64 << 20
CHUNK_MIN = 1024
CHUNK_MAX = 8192
CHUNK_CUDA = 16384
#: CPU outputs of at least this many bytes are allocated on transparent huge pages.  Smaller ones come from the
#: C heap, which hands a freed block to the next call without new page faults (glibc maps anything larger afresh).
_HUGE_PAGE_MIN_BYTES = 32 << 20
#: The paper's image side [px], at which ``hull_scale: auto`` draws the hull at its true size.
PAPER_IMAGE_SIZE = int(PROTOCOL["image_size"])


def hull_scale_for(render_cfg: dict) -> float:
    """The hull's drawn scale that a config's ``render`` section asks for: ``hull_scale`` as a number, or
    ``auto`` for PAPER_IMAGE_SIZE / size (1 at the paper's 160 px), so that the boat covers as many
    pixels as in the paper's images."""
    value = render_cfg["hull_scale"]
    if value == "auto":
        return PAPER_IMAGE_SIZE / int(render_cfg["size"])
    return _check_hull_scale(value, "render.hull_scale ('auto' or a number)")


@functools.cache
def _geometry(boat: int, size: int, hull_scale: float = 1.0):
    """Edges, patch size and colours of boat index ``boat`` at image side ``size``, its hull drawn
    ``hull_scale`` times its size.

    Returns (edges, patch, reach, colours): ``edges`` (E + 1, 3) float64 rows
    (n_x, n_y, d) of the outward unit normals and offsets (n . p <= d inside) of
    the hull's E edges in body metres, followed by the mark's cut (-1, 0, -bow_cut);
    ``patch`` the side P of the pixel patch that holds every pixel the boat can
    touch and ``reach`` its half-width in pixels about the boat centre;
    ``colours`` per channel (WATER, HULL - WATER, MARK - HULL).
    """
    m = MORPHOLOGIES[BOATS[boat]]
    hull = np.asarray(m.hull, dtype=np.float64) * hull_scale
    nxt = np.roll(hull, -1, axis=0)
    edge = nxt - hull
    normal = np.stack([edge[:, 1], -edge[:, 0]], axis=1)  # outward for a CCW polygon
    normal /= np.linalg.norm(normal, axis=1, keepdims=True)
    offset = np.sum(normal * hull, axis=1)
    edges = np.concatenate([np.c_[normal, offset], [[-1.0, 0.0, -float(m.bow_cut) * hull_scale]]])
    # Pixels with any coverage lie inside the hull offset outward by half a pixel
    # (per edge, as the max-edge distance does); bound that polygon's vertices.
    scale = size / WORKSPACE
    grown = offset + 0.5 / scale
    reach = 0.0
    for k in range(len(hull)):
        a = np.array([normal[k - 1], normal[k]])
        corner = np.linalg.solve(a, np.array([grown[k - 1], grown[k]]))
        reach = max(reach, float(np.hypot(*corner)))
    reach = reach * scale + 1e-3
    patch = int(math.floor(2.0 * reach)) + 1
    water = np.array(WATER, dtype=np.float64)
    hullc = np.array(HULL_COLORS[m.name], dtype=np.float64)
    mark = np.array(MARK_COLOR, dtype=np.float64)
    colours = tuple((float(water[c]), float(hullc[c] - water[c]), float(mark[c] - hullc[c])) for c in range(3))
    return edges, patch, reach, colours


@functools.lru_cache(maxsize=64)
def _background(size: int, device: torch.device) -> torch.Tensor:
    """One background frame, flat (size * size * 3,) uint8 on ``device``."""
    return torch.tensor(WATER, dtype=torch.uint8).repeat(size * size).to(device)


def _new_output(nbytes: int, device: torch.device) -> torch.Tensor:
    """A fresh, uninitialised flat uint8 tensor of ``nbytes`` on ``device``.

    A CPU output of at least ``_HUGE_PAGE_MIN_BYTES`` is an anonymous private memory map advised onto
    transparent huge pages: the background fill touches every byte of a fresh output, and on 4 KiB pages
    that costs a page fault every 4 KiB (about 19 per 160 px frame), most of a large render's time.  Any
    other output (smaller, on another device, or where the system refuses the advice) is a plain
    ``torch.empty``.
    """
    if device.type == "cpu" and nbytes >= _HUGE_PAGE_MIN_BYTES and hasattr(mmap, "MADV_HUGEPAGE"):
        try:
            buf = mmap.mmap(-1, nbytes, flags=mmap.MAP_PRIVATE | mmap.MAP_ANONYMOUS)
            buf.madvise(mmap.MADV_HUGEPAGE)
        except (OSError, ValueError):
            pass
        else:
            return torch.frombuffer(buf, dtype=torch.uint8)  # the tensor keeps the map alive
    return torch.empty(nbytes, dtype=torch.uint8, device=device)


@functools.lru_cache(maxsize=64)
def _patch_offsets(patch: int, size: int, device: torch.device) -> torch.Tensor:
    """(P * P * 3,) int64 offsets of a P x P patch's bytes from its first byte, row-major in a frame of ``size``."""
    rows = torch.arange(patch, dtype=torch.int64) * (size * 3)
    return (rows[:, None] + torch.arange(patch * 3, dtype=torch.int64)).reshape(-1).to(device)


def _boat_indices(boat, n: int) -> int | np.ndarray:
    """``boat`` as one index into BOATS (all frames) or an (n,) int64 array of indices."""
    if isinstance(boat, str):
        if boat not in MORPHOLOGIES:
            raise ValueError(f"unknown boat {boat!r}; expected one of {BOATS}")
        return BOATS.index(boat)
    if isinstance(boat, torch.Tensor):
        boat = boat.detach().cpu().numpy()
    arr = np.asarray(boat)
    if arr.shape != (n,):
        raise ValueError(f"boat must be a name or a length-{n} sequence, got shape {arr.shape}")
    if arr.dtype.kind in "USO":
        names = arr.astype(str)
        bad = sorted(set(names.tolist()) - set(BOATS))
        if bad:
            raise ValueError(f"unknown boats {bad}; expected names in {BOATS}")
        idx = np.zeros(n, dtype=np.int64)
        for k, name in enumerate(BOATS):
            idx[names == name] = k
        return idx
    if arr.dtype.kind not in "iu" and n:
        raise ValueError(f"boat indices must be integers, got dtype {arr.dtype}")
    idx = arr.astype(np.int64)
    if n and (idx.min() < 0 or idx.max() >= len(BOATS)):
        raise ValueError(f"boat indices must lie in [0, {len(BOATS)})")
    return idx


def _draw_group(out: torch.Tensor, frame_base: torch.Tensor, pose: torch.Tensor, boat: int, size: int,
                hull_scale: float) -> None:
    """Compute the patches of frames that all show boat ``boat`` and write them into the output.

    ``out``: flat contiguous uint8 output of a chunk of frames; ``frame_base``: (n,)
    flat pixel index of each frame's first pixel in ``out``; ``pose``: (n, 3) float32.
    """
    edges, patch, reach, colours = _geometry(boat, size, hull_scale)
    dev = pose.device
    n = pose.shape[0]
    scale = size / WORKSPACE
    f32 = torch.float32
    # Trigonometry in float64 then rounded: the same float32 whatever the element's place in the batch.
    psi = pose[:, 2].double()
    cos, sin = torch.cos(psi).to(f32), torch.sin(psi).to(f32)  # (n,)
    ex = torch.tensor(edges[:, 0], dtype=f32, device=dev)[:, None]
    ey = torch.tensor(edges[:, 1], dtype=f32, device=dev)[:, None]
    # 0.5 + s d: folds the half-pixel of the coverage into each edge's column term.
    ed = torch.tensor(0.5 + scale * edges[:, 2], dtype=f32, device=dev)[:, None, None]
    nwx = cos * ex - sin * ey  # (E+1, n) world normals
    nwy = sin * ex + cos * ey
    # Boat centre in pixel-index coordinates: column u = s x - 0.5, row v = s (10 - y) - 0.5.
    sx = pose[:, 0] * scale
    sy = pose[:, 1] * scale
    col0 = torch.floor(sx - (0.5 + reach)) + 1.0
    row0 = torch.floor((size - 0.5 - reach) - sy) + 1.0
    col0 = col0.clamp_(0.0, float(size - patch))
    row0 = row0.clamp_(0.0, float(size - patch))
    ramp = torch.arange(patch, dtype=f32, device=dev)[:, None]
    # Offsets of the patch's pixel centres from the boat centre, in pixels (x right, y up).
    dx = (col0 + 0.5 - sx) + ramp  # (P, n)
    dy = ((size - 0.5) - row0 - sy) - ramp  # (P, n)
    # Inner coverage term per edge: 0.5 - sd = (0.5 + s d - n_x dx) - n_y dy.
    colterm = ed - nwx[:, None, :] * dx  # (E+1, P, n)
    rowterm = nwy[:, None, :] * dy  # (E+1, P, n)
    colterm = colterm[:, None, :, :]  # (E+1, 1, P, n): varies along a patch row
    rowterm = rowterm[:, :, None, :]  # (E+1, P, 1, n): varies down a patch column
    n_edges = edges.shape[0] - 1
    hull = colterm[0] - rowterm[0]  # (P, P, n)
    tmp = torch.empty_like(hull)
    for e in range(1, n_edges):
        torch.sub(colterm[e], rowterm[e], out=tmp)
        torch.minimum(hull, tmp, out=hull)
    mark = torch.sub(colterm[n_edges], rowterm[n_edges])
    torch.minimum(mark, hull, out=mark)
    hull.clamp_(0.0, 1.0)
    mark.clamp_(0.0, 1.0)
    pix = torch.empty((patch, patch, 3, n), dtype=torch.uint8, device=dev)
    tmp2 = torch.empty_like(hull)
    for c, (base, k_hull, k_mark) in enumerate(colours):
        # base + c_hull (HULL - WATER) + c_mark (MARK - HULL), as separate exactly rounded float32 ops
        # (no fused multiply-add, whose use can differ between vectorised and tail loops).
        torch.mul(hull, k_hull, out=tmp)
        if k_mark != 0.0:
            tmp.add_(torch.mul(mark, k_mark, out=tmp2))
        tmp.add_(base + 0.5)  # round half up by truncation; values lie in [0.5, 255.5)
        pix[:, :, c].copy_(tmp)
    # Flat byte index of every patch byte, in the patches' (P, P, 3, n) order: the fixed in-patch offset plus the
    # patch's first byte.  Patches lie inside their frames and frames do not overlap, so the indices are unique
    # and the scatter is well defined.
    first = (frame_base + row0.long() * size + col0.long()) * 3
    idx = _patch_offsets(patch, size, dev)[:, None] + first
    out.scatter_(0, idx.view(-1), pix.view(-1))


def _check_hull_scale(hull_scale, what: str = "hull_scale") -> float:
    if isinstance(hull_scale, bool) or not isinstance(hull_scale, (int, float)) or not math.isfinite(hull_scale) \
            or hull_scale <= 0:
        raise ValueError(f"{what} must be a positive number, got {hull_scale!r}")
    return float(hull_scale)


def _render_torch(poses: torch.Tensor, boat, size: int, hull_scale: float) -> torch.Tensor:
    """The renderer on torch tensors: (N, 3) poses -> (N, size, size, 3) uint8 on the poses' device."""
    if poses.ndim != 2 or poses.shape[1] != 3:
        raise ValueError(f"poses must have shape (N, 3), got {tuple(poses.shape)}")
    if isinstance(size, bool) or not isinstance(size, (int, np.integer)) or size < 4:
        raise ValueError(f"size must be an integer >= 4, got {size!r}")
    size = int(size)
    hull_scale = _check_hull_scale(hull_scale)
    dev = poses.device
    n = poses.shape[0]
    idx = _boat_indices(boat, n)
    for b in range(len(BOATS)):
        if _geometry(b, size, hull_scale)[1] > size:
            raise ValueError(f"size {size} is too small for the boats' patch (the hull drawn {hull_scale:g}x)")
    frame_px = size * size
    flat = _new_output(n * frame_px * 3, dev)
    out = flat.view(n, size, size, 3)
    if n == 0:
        return out
    poses = poses.detach().to(torch.float32)
    if not bool(torch.isfinite(poses).all()):
        raise ValueError("poses must be finite")
    bg = _background(size, dev)
    if dev.type == "cuda":
        chunk = CHUNK_CUDA
    else:
        chunk = max(CHUNK_MIN, min(CHUNK_MAX, CHUNK_BYTES // (frame_px * 3)))
    groups = [(idx, None)] if isinstance(idx, int) else None
    idx_t = None if isinstance(idx, int) else torch.from_numpy(idx).to(dev)
    frames = flat.view(n, frame_px * 3)
    for start in range(0, n, chunk):
        stop = min(n, start + chunk)
        frames[start:stop].copy_(bg.expand(stop - start, -1))
        if groups is None:
            sub = idx_t[start:stop]
            parts = [(b, torch.nonzero(sub == b).flatten()) for b in range(len(BOATS))]
            todo = [(b, sel) for b, sel in parts if sel.numel()]
        else:
            todo = groups
        chunk_out = flat[start * frame_px * 3:stop * frame_px * 3]
        for b, sel in todo:
            if sel is None:
                local = torch.arange(stop - start, device=dev)
                pose = poses[start:stop]
            else:
                local = sel
                pose = poses[start:stop].index_select(0, sel)
            _draw_group(chunk_out, local * frame_px, pose, b, size, hull_scale)
    return out


def render(poses, boat: str | Sequence | np.ndarray | torch.Tensor, size: int, hull_scale: float = 1.0):
    """Render (N, 3) poses (x, y, psi) of ``boat`` as (N, size, size, 3) uint8 RGB frames, each hull drawn
    ``hull_scale`` times its size (1: its true size, as the figures draw it; the models' frames take
    ``hull_scale_for(cfg["render"])``).

    ``boat``: a name in BOATS for every frame, or a length-N sequence/array of
    names or of int indices into BOATS (one boat per frame).  ``size``: the image
    side in pixels.  A numpy (or array-like) ``poses`` gives a numpy array; a
    torch tensor is rendered with torch on its device and gives a uint8 tensor on
    that device.  See the module docstring for the conventions.
    """
    if isinstance(poses, torch.Tensor):
        return _render_torch(poses, boat, size, hull_scale)
    arr = np.ascontiguousarray(np.asarray(poses, dtype=np.float32))
    if not arr.flags.writeable:
        arr = arr.copy()  # torch.from_numpy warns on read-only arrays
    if arr.ndim != 2 or arr.shape[1] != 3:
        raise ValueError(f"poses must have shape (N, 3), got {arr.shape}")
    return _render_torch(torch.from_numpy(arr), boat, size, hull_scale).numpy()


__all__ = [
    "CHUNK_BYTES", "CHUNK_CUDA", "CHUNK_MAX", "CHUNK_MIN", "HULL_COLORS", "MARK_COLOR", "PAPER_IMAGE_SIZE", "WATER",
    "hull_scale_for", "render",
]
