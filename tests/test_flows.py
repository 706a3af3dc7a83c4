"""The ten flow families (flowmo.sim.flows)."""

import numpy as np
import pytest

from flowmo.seeding import rng_for
from flowmo.sim import BOATS, FLOW_FAMILIES, FlowBatch, make_flow, top_speed
from flowmo.sim.flows import FAMILIES

SOLENOIDAL = ("none", "uniform", "vortex", "double_gyre", "shear", "turbulent_patch", "random_fourier")
COMPRESSIBLE = ("source_sink", "source_sink_pair", "gradient")


def test_family_names_in_the_papers_order():
    assert FLOW_FAMILIES == ("none", "uniform", "vortex", "double_gyre", "source_sink", "source_sink_pair",
                             "gradient", "shear", "turbulent_patch", "random_fourier")
    for name in FLOW_FAMILIES:
        assert FAMILIES[name].field.__doc__, f"{name} states its formula"


@pytest.mark.parametrize("family", FLOW_FAMILIES)
def test_shapes(family):
    flow = make_flow(family, np.random.default_rng(0))
    assert flow.velocity(np.array([5.0, 5.0])).shape == (2,)
    assert flow.velocity(np.zeros((7, 2))).shape == (7, 2)
    assert flow.velocity(np.zeros((3, 4, 2))).shape == (3, 4, 2)
    with pytest.raises(ValueError, match="shape"):
        flow.velocity(np.zeros((4, 3)))


@pytest.mark.parametrize("family", FLOW_FAMILIES)
def test_determinism_per_seed(family):
    pts = np.random.default_rng(1).uniform(0, 10, (50, 2))
    a = make_flow(family, rng_for(7, "flow", family)).velocity(pts)
    b = make_flow(family, rng_for(7, "flow", family)).velocity(pts)
    assert np.array_equal(a, b)
    if family != "none":
        c = make_flow(family, rng_for(8, "flow", family)).velocity(pts)
        assert not np.allclose(a, c), "another seed gives another instance"


def _divergence(flow, pts, h=1e-4):
    ex, ey = np.array([h, 0.0]), np.array([0.0, h])
    dudx = (flow.velocity(pts + ex)[:, 0] - flow.velocity(pts - ex)[:, 0]) / (2 * h)
    dvdy = (flow.velocity(pts + ey)[:, 1] - flow.velocity(pts - ey)[:, 1]) / (2 * h)
    return dudx + dvdy


def _gradient_scale(flow, pts, h=1e-4):
    ex = np.array([h, 0.0])
    return np.abs((flow.velocity(pts + ex) - flow.velocity(pts - ex)) / (2 * h)).max()


@pytest.mark.parametrize("family", SOLENOIDAL)
def test_solenoidal_families_are_divergence_free(family):
    pts = np.random.default_rng(2).uniform(0, 10, (400, 2))
    for k in range(5):
        flow = make_flow(family, rng_for(3, family, k))
        div = _divergence(flow, pts)
        assert np.abs(div).max() < 1e-6 * max(1.0, _gradient_scale(flow, pts)), family


@pytest.mark.parametrize("family", COMPRESSIBLE)
def test_compressible_families_have_divergence(family):
    pts = np.random.default_rng(2).uniform(0, 10, (400, 2))
    flow = make_flow(family, rng_for(3, family, 0))
    assert np.abs(_divergence(flow, pts)).max() > 1e-3


@pytest.mark.parametrize("family", FLOW_FAMILIES)
def test_flow_speed_below_the_boats_control_authority(family, cfg):
    """Peak flow speed stays below the slowest boat's top speed: hard but controllable."""
    ranges = cfg["sim"]["boats"]
    slowest = min(
        top_speed(b, np.array([ranges[b][k][0] if k in ("thrust",) else ranges[b][k][1]
                               for k in ranges[b]]))
        for b in BOATS
    )
    g = np.stack(np.meshgrid(np.linspace(0, 10, 41), np.linspace(0, 10, 41)), -1)
    peaks = [np.linalg.norm(make_flow(family, rng_for(5, family, k)).velocity(g), axis=-1).max() for k in range(40)]
    assert max(peaks) < 0.9 * slowest, f"{family}: peak {max(peaks):.3f} vs slowest top speed {slowest:.3f}"
    if family != "none":
        assert np.median(peaks) > 0.1, "the flow is strong enough to matter"


def test_flow_batch_equals_each_flow(rng):
    flows = [make_flow(FLOW_FAMILIES[i % 10], rng) for i in range(37)]
    pts = rng.uniform(0, 10, (37, 2))
    batch = FlowBatch(flows).velocity(pts)
    single = np.stack([f.velocity(p) for f, p in zip(flows, pts)])
    np.testing.assert_allclose(batch, single, rtol=1e-14, atol=1e-15)


def test_unknown_family_is_refused(rng):
    with pytest.raises(ValueError, match="unknown flow family"):
        make_flow("tsunami", rng)
