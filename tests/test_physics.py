"""Physics invariants of the simulator (flowmo.sim.dynamics)."""

import numpy as np
import pytest

from flowmo.sim import (
    BOATS,
    FLOW_FAMILIES,
    MORPHOLOGIES,
    Dynamics,
    Flow,
    VehicleParams,
    make_flow,
    rollout,
    rollout_batch,
    sample_vehicle,
    top_speed,
)

NO_FLOW = Flow("none", {})


def state(x=5.0, y=5.0, psi=0.0, u=0.0, v=0.0, r=0.0):
    return np.array([x, y, psi, u, v, r, 0.0, 0.0, 0.0])


def kinetic_energy(params: VehicleParams, s):
    return 0.5 * params["mass"] * (s[:, 3] ** 2 + s[:, 4] ** 2) + 0.5 * params["inertia"] * s[:, 5] ** 2


@pytest.mark.parametrize("boat", BOATS)
def test_no_thrust_no_flow_dissipates_kinetic_energy(boat, rng):
    for _ in range(5):
        p = sample_vehicle(boat, rng)
        s0 = state(psi=rng.uniform(-3, 3), u=rng.uniform(-0.8, 0.8), v=rng.uniform(-0.4, 0.4), r=rng.uniform(-1, 1))
        s = rollout(boat, p, NO_FLOW, s0, np.zeros((200, 3)))
        ke = kinetic_energy(p, s)
        assert np.all(np.diff(ke) <= 1e-12), "kinetic energy must not grow without thrust or flow"
        assert ke[-1] < 0.05 * ke[0]


@pytest.mark.parametrize("boat", BOATS)
def test_passive_drift_in_uniform_flow_approaches_flow_velocity(boat, rng):
    p = sample_vehicle(boat, rng)
    flow = Flow("uniform", {"speed": np.float64(0.3), "angle": np.float64(2.0)})
    s = rollout(boat, p, flow, state(x=5.0, y=3.0, psi=0.7), np.zeros((150, 3)))
    c, sn = np.cos(s[:, 2]), np.sin(s[:, 2])
    world_v = np.stack([s[:, 3] * c - s[:, 4] * sn, s[:, 3] * sn + s[:, 4] * c], -1)
    target = flow.velocity(np.zeros(2))
    err = np.linalg.norm(world_v - target, axis=1)
    assert err[0] > 0.29 and err[-1] < 0.01, err[[0, -1]]
    assert np.all(np.diff(err[5:]) <= 1e-9), "the gap to the flow velocity shrinks monotonically"


def test_rk4_error_shrinks_at_fourth_order(rng):
    p = sample_vehicle("twin", rng)
    flow = Flow("vortex", {"speed": np.float64(0.3), "cx": np.float64(5.0), "cy": np.float64(5.0),
                           "radius": np.float64(2.5)})
    s0 = np.array([3.0, 4.0, 0.3, 0.4, 0.05, 0.1, 0, 0, 0])
    a = np.tile([0.8, 0.5, 0.0], (20, 1))
    ref = rollout("twin", p, flow, s0, a, dt=0.2, substeps=512)
    err = [np.abs(rollout("twin", p, flow, s0, a, dt=0.2, substeps=k) - ref).max() for k in (2, 4, 8, 16)]
    ratios = np.array(err[:-1]) / np.array(err[1:])
    order = np.log2(ratios)
    assert np.all(order > 3.5) and order[-1] < 4.6, f"observed orders {order}"


def test_triangle_pushes_sideways_and_twin_cannot(rng):
    # the twin's thrust configuration has no sway row: no command gives a sideways force
    B = MORPHOLOGIES["twin"].B
    assert np.allclose(B[1], 0.0) and np.linalg.matrix_rank(B) == 2
    assert np.linalg.matrix_rank(MORPHOLOGIES["triangle"].B) == 3
    # triangle: allocate a pure port-side force; it translates sideways without turning
    pt = sample_vehicle("triangle", rng)
    a = np.linalg.solve(MORPHOLOGIES["triangle"].B, [0.0, 1.0, 0.0])
    a = a / np.abs(a).max()
    s = rollout("triangle", pt, NO_FLOW, state(psi=0.0), np.tile(a, (60, 1)))
    assert s[-1, 1] - 5.0 > 0.5, "triangle moved sideways"
    assert abs(s[-1, 0] - 5.0) < 0.05 and abs(s[-1, 2]) < 0.02
    # twin: from rest no command gives a sway acceleration, and no command translates it sideways while
    # it holds its heading: lateral motion needs a turn
    pw = sample_vehicle("twin", rng)
    grid = np.linspace(-1, 1, 21)
    cmds = np.array([[a1, a2, 0.0] for a1 in grid for a2 in grid])
    n = len(cmds)
    s = rollout_batch(["twin"] * n, np.tile(pw.values, (n, 1)), [NO_FLOW] * n, np.tile(state(), (n, 1)),
                      np.repeat(cmds[:, None], 30, axis=1))
    assert np.abs(s[:, 1, 4]).max() < 1e-3 * np.abs(s[:, 1, 3]).max()
    holds = np.abs(s[:, -1, 2]) < 0.05
    assert holds.sum() >= 10
    assert np.abs(s[holds, -1, 1] - 5.0).max() < 0.02


def test_twin_ignores_third_command_and_commands_saturate(rng):
    p = sample_vehicle("twin", rng)
    a = rng.uniform(-1, 1, (40, 3))
    b = a.copy()
    b[:, 2] = rng.uniform(-5, 5, 40)
    assert np.array_equal(rollout("twin", p, NO_FLOW, state(), a), rollout("twin", p, NO_FLOW, state(), b))
    pt = sample_vehicle("triangle", rng)
    assert np.array_equal(rollout("triangle", pt, NO_FLOW, state(), np.full((10, 3), 1.0)),
                          rollout("triangle", pt, NO_FLOW, state(), np.full((10, 3), 7.0)))


def test_actuator_lag_is_first_order(rng):
    p = sample_vehicle("triangle", rng)
    s = rollout("triangle", p, NO_FLOW, state(), np.full((30, 3), 1.0), dt=0.1, substeps=16)
    t = 0.1 * np.arange(31)
    expected = p["thrust"] * (1 - np.exp(-t / p["tau"]))
    assert np.allclose(s[:, 6], expected, rtol=1e-5, atol=1e-7)


def test_top_speed_is_reached_in_still_water(rng):
    p = sample_vehicle("twin", rng)
    u_top = top_speed("twin", p.values)
    s = rollout("twin", p, NO_FLOW, state(x=1.0, u=0.9 * u_top), np.tile([1.0, 1.0, 0.0], (60, 1)))
    assert s[-1, 0] < 10.0
    assert s[-1, 3] == pytest.approx(u_top, rel=1e-3)


def test_workspace_wall_keeps_vehicles_inside(rng):
    p = sample_vehicle("triangle", rng)
    flow = Flow("uniform", {"speed": np.float64(0.4), "angle": np.float64(0.0)})  # pushes into x = 10
    s = rollout("triangle", p, flow, state(x=9.0, y=5.0, psi=0.3), np.zeros((200, 3)))
    assert s[:, 0].max() <= 10.0 and s[:, 0].min() >= 0.0
    assert s[-1, 0] == 10.0
    world_vx = s[-1, 3] * np.cos(s[-1, 2]) - s[-1, 4] * np.sin(s[-1, 2])
    assert world_vx <= 1e-12, "no velocity out of the workspace at the wall"


def test_batched_rollout_equals_single_rollouts(rng):
    n = 24
    boats = [BOATS[i % 2] for i in range(n)]
    params = [sample_vehicle(b, rng) for b in boats]
    flows = [make_flow(FLOW_FAMILIES[i % 10], rng) for i in range(n)]
    s0 = np.stack([state(*rng.uniform(2, 8, 2), psi=rng.uniform(-3, 3), u=0.3) for _ in range(n)])
    acts = rng.uniform(-1, 1, (n, 30, 3))
    batch = rollout_batch(boats, np.stack([p.values for p in params]), flows, s0, acts)
    assert batch.shape == (n, 31, 9)
    for i in range(n):
        single = rollout(boats[i], params[i], flows[i], s0[i], acts[i])
        np.testing.assert_allclose(batch[i], single, rtol=1e-13, atol=1e-13)
    # the one-step API agrees with the rollout
    dyn = Dynamics(boats, np.stack([p.values for p in params]), flows, 0.1, 2)
    np.testing.assert_allclose(dyn.step(s0, acts[:, 0]), batch[:, 1], rtol=1e-13, atol=1e-13)


def test_bad_inputs_are_refused(rng):
    p = sample_vehicle("twin", rng)
    with pytest.raises(ValueError, match="boat"):
        sample_vehicle("catamaran", rng)
    with pytest.raises(ValueError, match="triangle"):
        rollout("triangle", p, NO_FLOW, state(), np.zeros((3, 3)))
    with pytest.raises(ValueError, match="actions"):
        rollout("twin", p, NO_FLOW, state(), np.zeros((3, 2)))
    with pytest.raises(ValueError, match="dt"):
        rollout("twin", p, NO_FLOW, state(), np.zeros((3, 3)), dt=-0.1)
