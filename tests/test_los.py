"""The LOS reference controllers (flowmo.plan.los): each reaches a goal, estimates a current and holds
its pinned floor under flow."""

import numpy as np
import pytest
from conftest import floor_episodes

from flowmo.config import default_config
from flowmo.plan.los import LOS_METHODS, LOSController, LOSSettings
from flowmo.plan.runner import run_los
from flowmo.plan.tasks import GOAL_RADIUS, TASKS, sample_task
from flowmo.seeding import rng_for
from flowmo.sim import BOATS, Flow, make_flow, sample_vehicle
from flowmo.sim.vehicles import MORPHOLOGIES

#: The default profile's LOS settings (plan.los).
SETTINGS = LOSSettings.from_config(default_config()["plan"]["los"])


@pytest.mark.parametrize("boat", BOATS)
@pytest.mark.parametrize("method", LOS_METHODS)
def test_every_los_controller_reaches_a_goal_without_flow(method, boat):
    rng = rng_for(11, "los-test", method, boat)
    n = 6
    insts = [sample_task("reach", rng) for _ in range(n)]
    params = np.stack([sample_vehicle(boat, rng).values for _ in range(n)])
    res = run_los(method, [boat] * n, params, [Flow("none", {})] * n, insts, 0.1, 2, SETTINGS)
    assert res["success"].all(), res["final_distance"]
    assert np.all(res["final_distance"] < GOAL_RADIUS)
    assert np.all(res["steps"] < 300) and np.all(res["energy"] > 0)
    assert np.all(np.abs(res["actions"]) <= 1.0)
    if boat == "twin":
        assert np.all(res["actions"][..., 2] == 0.0)


def test_nominal_surge_model_is_the_centre_of_the_default_boats_and_inverts():
    """The estimator's and the compensation's nominal boat is the default profile's (one fact, one place)."""
    from flowmo.plan.los import NOMINAL, nominal_command, nominal_speed

    boats = default_config()["sim"]["boats"]
    for boat in BOATS:
        for key, value in NOMINAL.items():
            assert value == pytest.approx(np.mean(boats[boat][key])), (boat, key)
    c = np.linspace(0.0, 1.0, 11)
    np.testing.assert_allclose(nominal_command(nominal_speed(c, 2.0), 2.0), c, atol=1e-12)


def test_current_estimate_converges_to_a_uniform_current_on_the_nominal_boat():
    """Belleter-style estimate: ground velocity minus the nominal model's water velocity is the current."""
    from flowmo.plan.los import NOMINAL
    from flowmo.sim import STATE_DIM, Dynamics
    from flowmo.sim.vehicles import PARAM_NAMES

    cfg_boats = default_config()["sim"]["boats"]["twin"]
    params = np.array([[NOMINAL.get(k, np.mean(cfg_boats[k])) for k in PARAM_NAMES]])
    rng = rng_for(3, "estimate")
    flow = make_flow("uniform", rng)
    true = flow.velocity(np.array([[5.0, 5.0]]))[0]
    dyn = Dynamics(["twin"], params, [flow], 0.1, 2)
    ctrl = LOSController("estimator_los", ["twin"], 0.1, SETTINGS)
    state = np.zeros((1, STATE_DIM))
    state[0, :3] = (1.0, 5.0, 0.0)
    for _ in range(70):  # toward a far goal at full surge (7 s, still inside the workspace)
        state = dyn.step(state, ctrl.act(state[:, :3], np.array([[1.0, 5.0]]), np.array([[40.0, 5.0]])))
    assert 0.5 < state[0, 0] < 9.5 and 0.5 < state[0, 1] < 9.5, "the check needs the boat clear of the walls"
    est = ctrl.current[0]
    # direction right; magnitude within a factor 2 (measured 0.40 against 0.23 m/s): the boat heads off its
    # course against the current and so also slips sideways through the water, which the estimate, taking
    # sway through water as small, counts as current
    assert est @ true / (np.linalg.norm(est) * np.linalg.norm(true)) > 0.95, (est, true)
    assert 0.5 < np.linalg.norm(est) / np.linalg.norm(true) < 2.0, (est, true)


def test_runs_are_deterministic_and_oracle_needs_the_flow():
    rng = rng_for(5, "det")
    insts = [sample_task("square", rng) for _ in range(3)]
    params = np.stack([sample_vehicle("triangle", rng).values for _ in range(3)])
    flows = [make_flow("vortex", rng) for _ in range(3)]
    a = run_los("oracle_los", ["triangle"] * 3, params, flows, insts, 0.1, 2, SETTINGS)
    b = run_los("oracle_los", ["triangle"] * 3, params, flows, insts, 0.1, 2, SETTINGS)
    assert all(np.array_equal(a[k], b[k], equal_nan=True) for k in a)
    ctrl = LOSController("oracle_los", ["twin"], 0.1, SETTINGS)
    with pytest.raises(ValueError, match="true local flow"):
        ctrl.act(np.zeros((1, 3)), np.zeros((1, 2)), np.ones((1, 2)))
    with pytest.raises(ValueError, match="unknown LOS method"):
        LOSController("magic_los", ["twin"], 0.1, SETTINGS)


def test_route_cost_rewards_progress_past_waypoints():
    from flowmo.plan.planner import route_cost

    goals = np.array([[[1.0, 0.0], [2.0, 0.0], [2.0, 0.0]]])  # two goals, padded
    idx, n_goals = np.array([0]), np.array([2])
    hover = np.tile([0.7, 0.0], (1, 1, 10, 1))  # just outside the first goal's radius
    through = np.linspace([0.5, 0.0], [2.0, 0.0], 10)[None, None]  # passes the waypoint
    c = route_cost(np.concatenate([hover, through], axis=1), goals, idx, n_goals)
    assert c[0, 1] < c[0, 0]
    # arriving at a waypoint never raises the cost-to-go
    at = np.tile([1.0 - 0.6, 0.0], (1, 1, 1, 1))
    before = np.tile([1.0 - 0.7, 0.0], (1, 1, 1, 1))
    assert route_cost(at, goals, idx, n_goals)[0, 0] <= route_cost(before, goals, idx, n_goals)[0, 0]


#: Successes of each LOS controller on ``floor_episodes(boat, 4)`` (48 episodes per boat, in three strong
#: families), pinned a few below what they reach (measured: twin PID 36, No-Flow 17, Estimator 44, Oracle 45;
#: triangle PID 47, the others 48).  The calibrated world's pattern (paper/PROTOCOL.md section 15) is pinned
#: too: on the twin, No-Flow LOS, which ignores transport, fails most of these episodes (at most
#: ``NOFLOW_TWIN_CEILING``) and the controllers that correct drift beat it; the triangle never needs to.
LOS_FLOORS = {"twin": {"pid_los": 33, "noflow_los": 14, "estimator_los": 41, "oracle_los": 42},
              "triangle": {"pid_los": 45, "noflow_los": 46, "estimator_los": 46, "oracle_los": 46}}
NOFLOW_TWIN_CEILING = 22


@pytest.mark.parametrize("boat", BOATS)
def test_los_controllers_reach_their_pinned_floor_and_the_oracle_beats_no_flow(boat):
    insts, params, flows = floor_episodes(boat, 4)
    success = {m: run_los(m, [boat] * len(insts), params, flows, insts, 0.1, 2, SETTINGS)["success"]
               for m in LOS_METHODS}
    for m, floor in LOS_FLOORS[boat].items():
        assert success[m].sum() >= floor, f"{m} on the {boat}: {success[m].sum()}/{len(insts)} < floor {floor}"
        per_task = success[m].reshape(len(TASKS), -1).sum(1)
        if (boat, m) != ("twin", "noflow_los"):  # that one may fail a whole task in strong flow
            assert per_task.min() >= 1, f"{m} on the {boat} fails every episode of a task: {per_task}"
    assert success["oracle_los"].sum() >= success["noflow_los"].sum(), "knowing the flow never hurts here"
    if boat == "twin":
        n = {m: int(s.sum()) for m, s in success.items()}
        assert n["noflow_los"] <= NOFLOW_TWIN_CEILING, f"No-Flow LOS no longer fails under flow: {n}"
        assert n["noflow_los"] < n["pid_los"] < n["estimator_los"], f"the paper's order is lost: {n}"


#: plan.los at the values the controllers had as constants before they were settings.
FIXED_DETAILS = LOSSettings(cruise={"twin": 1.0, "triangle": 1.0}, slow_radius={"twin": 8.0, "triangle": 1.5})


@pytest.mark.parametrize("method", LOS_METHODS)
def test_the_settings_at_the_former_constants_give_the_former_commands_bit_for_bit(method):
    """Both boats in one batch, in strong flows, through every task's goals: the controller with ``plan.los`` at
    the former constants and the former controller (``tests/los_fixed_details.py``) give the same commands,
    every step, bit for bit (signs of zeros included: the trajectories store them)."""
    from los_fixed_details import LOSController as Former

    from flowmo.plan.runner import run_episodes

    commands = {}
    for name, make in (("now", lambda boats: LOSController(method, boats, 0.1, FIXED_DETAILS)),
                       ("former", lambda boats: Former(method, boats, 0.1))):
        got = []
        for boat in BOATS:
            insts, params, flows = floor_episodes(boat, 1)
            ctrl = make([boat] * len(insts))

            def policy(t, state, tracker, dyn, ctrl=ctrl):
                flow = dyn.flow.velocity(state[dyn.order, :2])[dyn.inverse] if method == "oracle_los" else None
                return ctrl.act(state[:, :3], tracker.segment_start(), tracker.goal(), flow)

            got.append(run_episodes(policy, [boat] * len(insts), params, flows, insts, 0.1, 2)["actions"])
        commands[name] = got
    for now, former in zip(commands["now"], commands["former"]):
        assert now.shape == former.shape and now.tobytes() == former.tobytes()


def test_the_cruise_command_bounds_the_surge_and_the_cross_track_sway_pulls_the_triangle_onto_its_line():
    """Far from the goal the surge command is the cruise command; the triangle, displaced 2 m left of its
    segment with no flow, pushes right (negative sway) with cross-track feedback and not without; the twin never
    pushes sideways."""
    pose = np.array([[0.0, 2.0, 0.0], [0.0, 2.0, 0.0]])
    start, goal = np.array([[0.0, 0.0], [0.0, 0.0]]), np.array([[30.0, 0.0], [30.0, 0.0]])
    slow = LOSSettings(cruise={"twin": 0.6, "triangle": 0.7}, slow_radius={"twin": 8.0, "triangle": 1.5})
    twin = LOSController("noflow_los", ["twin"], 0.1, slow).act(pose[:1, :], start[:1], goal[:1])
    assert 0 < (twin[0, 0] + twin[0, 1]) / 2 <= 0.6
    B = MORPHOLOGIES["triangle"].B
    for gain, pushes in ((0.0, False), (1.5, True)):
        s = LOSSettings(cruise={"twin": 1.0, "triangle": 0.7}, slow_radius={"twin": 8.0, "triangle": 1.5},
                        cross_track_sway=gain)
        cmd = LOSController("noflow_los", ["triangle"], 0.1, s).act(pose[1:, :], start[1:], goal[1:])
        sway = (cmd @ B.T)[0, 1]  # the wrench the commands make
        assert (sway < -1e-6) if pushes else abs(sway) < 1e-9, (gain, sway)
