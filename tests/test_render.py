"""Properties of the clean renderer ``flowmo.render`` (and a smoke test of the figure overlay)."""

import inspect

import numpy as np
import pytest
import torch

import flowmo.render as render_mod
from flowmo.render import hull_scale_for, render
from flowmo.sim.vehicles import BOATS, MORPHOLOGIES

WATER = np.array(render_mod.WATER, dtype=np.int64)
MARK = np.array(render_mod.MARK_COLOR, dtype=np.int64)
#: Hull scales the models' frames may take: the true size, the values measured for the default profile's
#: 32 px, and ``auto`` at the test profile's 24 px (160 / 24).
HULL_SCALES = [1.0, 2.5, 4.0, 5.0, 160 / 24]


def random_poses(rng, n, lo=0.5, hi=9.5):
    return np.c_[rng.uniform(lo, hi, (n, 2)), rng.uniform(-np.pi, np.pi, n)]


def pixel_centres(size):
    """World (x, y) of every pixel centre, each (size, size), by the documented convention."""
    c = (np.arange(size) + 0.5) * 10.0 / size
    x = np.broadcast_to(c[None, :], (size, size))
    y = np.broadcast_to(10.0 - c[:, None], (size, size))
    return x, y


def brute_force(pose, boat, size, hull_scale=1.0):
    """Full-frame float64 evaluation of the documented analytic coverage, the hull and its mark drawn
    ``hull_scale`` times their size (slow; small sizes only)."""
    m = MORPHOLOGIES[boat]
    hull_poly, bow_cut = m.hull * hull_scale, m.bow_cut * hull_scale
    x, y = pixel_centres(size)
    px, py, psi = (float(np.float32(v)) for v in pose)
    c, s = np.cos(psi), np.sin(psi)
    bx = c * (x - px) + s * (y - py)
    by = -s * (x - px) + c * (y - py)
    edge = np.roll(hull_poly, -1, axis=0) - hull_poly
    nrm = np.c_[edge[:, 1], -edge[:, 0]] / np.linalg.norm(edge, axis=1)[:, None]
    off = np.sum(nrm * hull_poly, axis=1)
    scale = size / 10.0
    sd = np.max([(nrm[k, 0] * bx + nrm[k, 1] * by - off[k]) * scale for k in range(len(off))], axis=0)
    sd_mark = np.maximum(sd, (bow_cut - bx) * scale)
    ch = np.clip(0.5 - sd, 0, 1)[..., None]
    cm = np.clip(0.5 - sd_mark, 0, 1)[..., None]
    hull = np.array(render_mod.HULL_COLORS[boat], dtype=np.float64)
    img = WATER * (1 - ch) + hull * (ch - cm) + MARK * cm
    return np.floor(img + 0.5)


def coverages(img, boat):
    """Per-pixel (hull, mark) coverage recovered from the colours (least squares of the linear colour mix)."""
    hull = np.array(render_mod.HULL_COLORS[boat], dtype=np.float64)
    basis = np.stack([hull - WATER, MARK - hull], axis=1)  # (3, 2)
    coef, *_ = np.linalg.lstsq(basis, (img.reshape(-1, 3) - WATER).T, rcond=None)
    return coef[0].reshape(img.shape[:2]), coef[1].reshape(img.shape[:2])


def area_and_centroid(poly):
    x, y = poly[:, 0], poly[:, 1]
    xn, yn = np.roll(x, -1), np.roll(y, -1)
    cross = x * yn - xn * y
    a = cross.sum() / 2
    return a, np.array([((x + xn) * cross).sum(), ((y + yn) * cross).sum()]) / (6 * a)


@pytest.mark.parametrize("size", [16, 17, 33, 64, 160])
@pytest.mark.parametrize("boat", BOATS)
def test_shape_dtype(rng, boat, size):
    poses = random_poses(rng, 5)
    out = render(poses, boat, size)
    assert isinstance(out, np.ndarray)
    assert out.shape == (5, size, size, 3) and out.dtype == np.uint8
    assert out.flags.c_contiguous
    t = render(torch.from_numpy(poses), boat, size)
    assert isinstance(t, torch.Tensor) and t.dtype == torch.uint8 and tuple(t.shape) == (5, size, size, 3)
    assert render(poses[:0], boat, size).shape == (0, size, size, 3)


@pytest.mark.parametrize("size", [16, 33, 64])
@pytest.mark.parametrize("boat", BOATS)
def test_matches_full_frame_coverage(rng, boat, size):
    """The patch renderer equals a full-frame evaluation of the documented coverage (patch is big enough)."""
    poses = random_poses(rng, 40, lo=-0.3, hi=10.3)
    out = render(poses, boat, size).astype(np.int64)
    ref = np.stack([brute_force(p, boat, size) for p in poses])
    assert np.abs(out - ref).max() <= 1
    assert np.mean(out != ref) < 1e-3


@pytest.mark.parametrize("hull_scale", HULL_SCALES[1:])
@pytest.mark.parametrize("boat", BOATS)
def test_a_scaled_hull_matches_full_frame_coverage(rng, boat, hull_scale):
    """Drawn k times its size, the hull still equals the full-frame coverage of the scaled polygon: the
    patch holds every pixel it touches, at the border too (poses just outside the workspace)."""
    size = 24 if hull_scale > 6 else 32
    poses = random_poses(rng, 30, lo=-0.5, hi=10.5)
    out = render(poses, boat, size, hull_scale).astype(np.int64)
    ref = np.stack([brute_force(p, boat, size, hull_scale) for p in poses])
    assert np.abs(out - ref).max() <= 1
    assert np.mean(out != ref) < 1e-3
    alone = np.stack([render(p[None], boat, size, hull_scale)[0] for p in poses])
    np.testing.assert_array_equal(out, alone)  # and a frame is the same alone as in its batch


def test_hull_scale_auto_is_the_paper_pixel_size():
    """``auto`` is 160 / size: exactly 1 at the paper's 160 px, whose frames are the bytes of the true hull."""
    assert hull_scale_for({"size": 160, "hull_scale": "auto"}) == 1.0
    assert hull_scale_for({"size": 32, "hull_scale": "auto"}) == 5.0
    assert hull_scale_for({"size": 24, "hull_scale": 2.5}) == 2.5
    poses = random_poses(np.random.default_rng(3), 20)
    for boat in BOATS:
        assert render(poses, boat, 160, hull_scale_for({"size": 160, "hull_scale": "auto"})).tobytes() == \
            render(poses, boat, 160).tobytes()
    for bad in ("big", 0, -1.0, float("nan"), float("inf"), True, None):
        with pytest.raises(ValueError, match="render.hull_scale"):
            hull_scale_for({"size": 32, "hull_scale": bad})


def test_per_frame_boats_equal_per_boat_calls(rng):
    poses = random_poses(rng, 12)
    names = [BOATS[i % 2] for i in (0, 1, 1, 0, 1, 0, 0, 0, 1, 1, 0, 1)]
    idx = np.array([BOATS.index(b) for b in names])
    want = np.stack([render(poses[k:k + 1], b, 64)[0] for k, b in enumerate(names)])
    for spec in (names, tuple(names), np.array(names), idx, idx.tolist(), torch.from_numpy(idx)):
        np.testing.assert_array_equal(render(poses, spec, 64), want)
    for b in BOATS:
        sel = idx == BOATS.index(b)
        np.testing.assert_array_equal(render(poses[sel], b, 64), want[sel])


def test_deterministic(rng):
    poses = random_poses(rng, 50)
    boats = rng.integers(0, 2, 50)
    a = render(poses, boats, 64)
    b = render(poses.copy(), boats.copy(), 64)
    assert a.tobytes() == b.tobytes()


def test_batch_independence(rng, monkeypatch):
    """A frame depends only on its own pose and boat: not on batch size, neighbours, order or chunking."""
    poses = random_poses(rng, 37, lo=-0.5, hi=10.5)
    boats = rng.integers(0, 2, 37)
    alone = np.stack([render(poses[k:k + 1], BOATS[boats[k]], 48)[0] for k in range(37)])
    np.testing.assert_array_equal(render(poses, boats, 48), alone)
    perm = rng.permutation(37)
    np.testing.assert_array_equal(render(poses[perm], boats[perm], 48), alone[perm])
    monkeypatch.setattr(render_mod, "CHUNK_MIN", 5)
    monkeypatch.setattr(render_mod, "CHUNK_MAX", 5)
    np.testing.assert_array_equal(render(poses, boats, 48), alone)


@pytest.mark.parametrize("size", [64, 160])
@pytest.mark.parametrize("boat", BOATS)
def test_heading_is_visible(boat, size):
    scale = size / 10.0
    x, y = pixel_centres(size)
    for psi in np.linspace(-np.pi, np.pi, 9)[:-1] + 0.3:
        pose = np.array([[5.1, 4.9, psi]])
        a = render(pose, boat, size).astype(np.int64)[0]
        b = render(pose + [0.0, 0.0, np.pi], boat, size).astype(np.int64)[0]
        diff = np.abs(a - b).sum(-1)
        assert diff.max() > 150 and np.count_nonzero(diff > 30) >= 0.5 * scale
        heading, port = np.array([np.cos(psi), np.sin(psi)]), np.array([-np.sin(psi), np.cos(psi)])
        _, mark = coverages(a.astype(np.float64), boat)
        mark = np.clip(mark, 0, None)
        off = np.array([(mark * (x - 5.1)).sum(), (mark * (y - 4.9)).sum()]) / mark.sum() * scale
        assert off @ heading > 0.1 * scale and abs(off @ port) < 0.5 * (off @ heading)  # the bow half's centroid
        if size >= 160:  # the mark is a few pixels across: its pixels show the mark colour itself
            marked = np.linalg.norm(a - MARK, axis=-1) < 40
            assert marked.sum() >= 3
            off = np.array([x[marked].mean() - 5.1, y[marked].mean() - 4.9]) * scale
            assert off @ heading > 0.1 * scale and abs(off @ port) < 0.5 * (off @ heading)


@pytest.mark.parametrize("boat", BOATS)
def test_subpixel_motion(boat):
    size = 64
    px = 10.0 / size
    base = np.array([[4.93, 5.21, 0.37]])
    img0 = render(base, boat, size).astype(np.int64)
    changes = []
    for shift in (0.1, 0.3):
        img = render(base + [shift * px, 0.0, 0.0], boat, size).astype(np.int64)
        assert np.any(img != img0)
        changes.append(np.abs(img - img0).sum())
    assert 2.0 < changes[1] / changes[0] < 4.0


@pytest.mark.parametrize(("size", "hull_scale"), [(64, 1.0), (160, 1.0), (32, 4.0), (32, 5.0)])
@pytest.mark.parametrize("boat", BOATS)
def test_centroid_tracks_pose(rng, boat, size, hull_scale):
    scale = size / 10.0
    x, y = pixel_centres(size)
    area, cb = area_and_centroid(MORPHOLOGIES[boat].hull * hull_scale)
    poses = random_poses(rng, 6, lo=2.0, hi=8.0)
    for pose, img in zip(poses, render(poses, boat, size, hull_scale), strict=True):
        cov, _ = coverages(img.astype(np.float64), boat)
        assert cov.min() > -0.05 and cov.max() < 1.05
        got = np.array([(cov * x).sum(), (cov * y).sum()]) / cov.sum()
        c, s = np.cos(pose[2]), np.sin(pose[2])
        want = pose[:2] + [c * cb[0] - s * cb[1], s * cb[0] + c * cb[1]]
        assert np.linalg.norm(got - want) * scale < 0.5
        assert cov.sum() == pytest.approx(area * scale**2, rel=0.1)


@pytest.mark.parametrize("hull_scale", [1.0, 5.0])
@pytest.mark.parametrize("boat", BOATS)
def test_background_away_from_boat(rng, boat, hull_scale):
    size = 64
    scale = size / 10.0
    x, y = pixel_centres(size)
    poses = random_poses(rng, 10, lo=-1.0, hi=11.0)
    reach = MORPHOLOGIES[boat].radius * hull_scale * scale + 1.5
    for pose, img in zip(poses, render(poses, boat, size, hull_scale), strict=True):
        far = np.hypot(x - pose[0], y - pose[1]) * scale > reach
        assert np.all(img[far] == WATER)
    away = render(np.array([[-5.0, 5.0, 0.0], [5.0, 50.0, 1.0], [1e4, -1e4, 2.0]]), boat, size, hull_scale)
    assert np.all(away == WATER)


def test_torch_input_matches_numpy(rng):
    poses = random_poses(rng, 30, lo=-0.5, hi=10.5)
    boats = rng.integers(0, 2, 30)
    want = render(poses, boats, 64)
    for t in (torch.from_numpy(poses), torch.from_numpy(poses).float(), torch.from_numpy(poses).requires_grad_()):
        got = render(t, boats, 64)
        assert isinstance(got, torch.Tensor) and got.device == t.device and got.dtype == torch.uint8
        np.testing.assert_array_equal(got.numpy(), want)
    np.testing.assert_array_equal(render(poses.tolist(), "twin", 32), render(poses, "twin", 32))


def test_deterministic_mode(rng):
    """torch's deterministic mode gives the same bytes (the patch write is one scatter with unique indices)."""
    poses = random_poses(rng, 40, lo=-0.5, hi=10.5)
    boats = rng.integers(0, 2, 40)
    want = render(poses, boats, 40)
    before = torch.are_deterministic_algorithms_enabled()
    torch.use_deterministic_algorithms(True)
    try:
        np.testing.assert_array_equal(render(poses, boats, 40), want)
        np.testing.assert_array_equal(render(torch.from_numpy(poses), boats, 40).numpy(), want)
    finally:
        torch.use_deterministic_algorithms(before)


@pytest.mark.parametrize("size", [24, 32, 64, 160])
def test_batch_equals_frame_by_frame(rng, monkeypatch, size):
    """A batch (one boat or mixed, numpy or torch in, one chunk or many) equals rendering its frames one by one."""
    n = 23
    poses = random_poses(rng, n, lo=-0.5, hi=10.5)
    poses[:4] = [[0.0, 0.0, 0.3], [10.0, 10.0, -2.0], [0.0, 10.0, 1.0], [10.0, 0.0, 3.0]]  # patches clamped
    boats = rng.integers(0, 2, n)
    for spec in ("twin", "triangle", boats):
        names = [spec] * n if isinstance(spec, str) else [BOATS[b] for b in spec]
        alone = np.stack([render(poses[k:k + 1], names[k], size)[0] for k in range(n)])
        np.testing.assert_array_equal(render(poses, spec, size), alone)
        np.testing.assert_array_equal(render(torch.from_numpy(poses), spec, size).numpy(), alone)
        with monkeypatch.context() as m:
            m.setattr(render_mod, "CHUNK_MIN", 4)
            m.setattr(render_mod, "CHUNK_MAX", 4)
            np.testing.assert_array_equal(render(poses, spec, size), alone)


@pytest.mark.parametrize("huge_pages", [False, True])
def test_fresh_plain_output(rng, monkeypatch, huge_pages):
    """Every call returns a new contiguous array of exactly its own size, whether from ``torch.empty`` or, for a
    large CPU output, from a map on transparent huge pages; both give the same bytes."""
    poses = random_poses(rng, 300)
    want = render(poses, "twin", 160)
    if huge_pages:
        monkeypatch.setattr(render_mod, "_HUGE_PAGE_MIN_BYTES", 1)
    a = render(torch.from_numpy(poses), "twin", 160)
    b = render(torch.from_numpy(poses), "twin", 160)
    assert a.is_contiguous() and a.untyped_storage().nbytes() == a.numel()
    assert a.untyped_storage().data_ptr() != b.untyped_storage().data_ptr()
    np.testing.assert_array_equal(a.numpy(), want)
    np.testing.assert_array_equal(b.numpy(), want)
    c = render(poses, "twin", 160)
    assert c.flags.c_contiguous and c.flags.writeable and not np.shares_memory(c, render(poses, "twin", 160))
    np.testing.assert_array_equal(c, want)
    c[0, 0, 0] = 0  # the caller's to write


@pytest.mark.skipif(not torch.cuda.is_available(), reason="no CUDA device")
def test_cuda_renders_on_device(rng):
    poses = random_poses(rng, 300, lo=-0.5, hi=10.5)
    boats = rng.integers(0, 2, 300)
    got = render(torch.from_numpy(poses).cuda(), boats, 64)
    assert got.is_cuda and got.dtype == torch.uint8
    diff = np.abs(got.cpu().numpy().astype(np.int64) - render(poses, boats, 64))
    assert diff.max() <= 1 and np.mean(diff != 0) < 1e-4


@pytest.mark.parametrize("boat", BOATS)
def test_border_and_outside(boat):
    size = 32
    poses = np.array([
        [0.0, 0.0, 0.3], [10.0, 10.0, -2.0], [0.0, 10.0, 1.0], [10.0, 0.0, 3.0], [-0.2, 5.0, 0.0],
        [10.3, 5.0, np.pi], [5.0, -0.35, -1.5], [5.0, 10.1, 2.0], [-50.0, -50.0, 0.0], [1e6, 3.0, 0.0],
    ])
    out = render(poses, boat, size)
    assert out.shape == (len(poses), size, size, 3)
    for k in range(4):  # a boat centred on a corner shows a quarter of itself
        assert np.any(out[k] != WATER)
    assert np.all(out[-2:] == WATER)
    alone = np.stack([render(p[None], boat, size)[0] for p in poses])
    np.testing.assert_array_equal(out, alone)


def test_depends_only_on_pose_boat_size_and_hull_scale(rng):
    assert list(inspect.signature(render).parameters) == ["poses", "boat", "size", "hull_scale"]
    pose = random_poses(rng, 1)
    first = render(pose, "triangle", 64)
    others = random_poses(rng, 20)
    np.testing.assert_array_equal(render(np.concatenate([others, pose]), "triangle", 64)[-1], first[0])
    np.testing.assert_array_equal(render(pose, "triangle", 64), first)


def test_rejects_bad_input():
    with pytest.raises(ValueError):
        render(np.zeros((3, 2)), "twin", 32)
    with pytest.raises(ValueError):
        render(np.zeros((3, 3)), "canoe", 32)
    with pytest.raises(ValueError):
        render(np.zeros((3, 3)), ["twin", "twin"], 32)
    with pytest.raises(ValueError):
        render(np.zeros((3, 3)), [0, 1, 2], 32)
    with pytest.raises(ValueError):
        render(np.full((1, 3), np.nan), "twin", 32)
    for bad in (0, -2.0, float("nan"), True, "auto"):
        with pytest.raises(ValueError, match="hull_scale"):
            render(np.zeros((1, 3)), "twin", 32, bad)
    with pytest.raises(ValueError, match="too small for the boats' patch"):
        render(np.zeros((1, 3)), "twin", 16, 20.0)


def test_overlay_smoke():
    matplotlib = pytest.importorskip("matplotlib")
    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    from flowmo.figures.overlay import draw_flow, draw_goals, draw_trail, show_frame

    class Swirl:
        def velocity(self, xy):
            xy = np.asarray(xy, dtype=np.float64)
            return np.stack([5.0 - xy[..., 1], xy[..., 0] - 5.0], axis=-1) * 0.1

    poses = np.c_[np.linspace(1, 9, 20), np.linspace(2, 8, 20), np.zeros(20)]
    fig, ax = plt.subplots()
    try:
        im = show_frame(ax, render(poses[:1], "twin", 64)[0])
        assert tuple(im.get_extent()) == (0.0, 10.0, 0.0, 10.0)
        q = draw_flow(ax, Swirl(), n=7)
        assert q.N == 49
        assert len(draw_goals(ax, [[2.0, 3.0], [7.0, 7.0]])) == 3
        line = draw_trail(ax, poses)
        np.testing.assert_allclose(line.get_xydata(), poses[:, :2])
        fig.canvas.draw()
    finally:
        plt.close(fig)
