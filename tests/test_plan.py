"""Planning tasks, the task tracker and the LOS reference controllers (flowmo.plan)."""

import numpy as np
import pytest

from flowmo.plan.los import LOS_METHODS, LOSController
from flowmo.plan.runner import run_los
from flowmo.plan.tasks import GOAL_RADIUS, HOLD_STEPS, INSIDE, TASKS, TaskInstance, Tracker, sample_task
from flowmo.seeding import rng_for
from flowmo.sim import BOATS, Flow, make_flow, sample_vehicle


@pytest.mark.parametrize("task", TASKS)
def test_task_instances(task):
    a = [sample_task(task, rng_for(3, "task", task, i)) for i in range(20)]
    b = [sample_task(task, rng_for(3, "task", task, i)) for i in range(20)]
    for x, y in zip(a, b):
        assert np.array_equal(x.start, y.start) and np.array_equal(x.goals, y.goals)
        assert np.all((x.goals >= INSIDE[0]) & (x.goals <= INSIDE[1]))
    n_goals = {"reach": 1, "station_keeping": 1, "square": 4, "zigzag": 5}[task]
    assert {len(t.goals) for t in a} == {n_goals}
    with pytest.raises(ValueError, match="unknown task"):
        sample_task("slalom", rng_for(0))


def test_tracker_advances_goals_and_holds_the_station():
    corners = np.array([[1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 0.0]])
    route = TaskInstance("square", np.array([0.0, 0.0, 0.0]), corners)
    station = TaskInstance("station_keeping", np.array([0.0, 0.0, 0.0]), np.array([[2.0, 2.0]]))
    tr = Tracker([route, station])
    path = [[1.0, 0.1], [1.0, 1.0], [0.5, 1.0], [0.0, 1.0], [0.0, 0.0]]
    for p in path:
        tr.update(np.array([p, [2.0 + GOAL_RADIUS * 0.5, 2.0]]))
    assert tr.success[0] and tr.steps[0] == 5, "four corners in order; the last closes the square"
    assert not tr.success[1] and tr.hold[1] == 5
    for _ in range(HOLD_STEPS - 5):
        tr.update(np.array([[0.0, 0.0], [2.0, 2.0]]))
    assert tr.success[1] and tr.steps[1] == HOLD_STEPS
    assert np.array_equal(tr.segment_start()[0], [1.0, 0.0]) or tr.done[0]
    # leaving the station resets the hold
    tr2 = Tracker([station])
    for k in range(HOLD_STEPS):
        tr2.update(np.array([[2.0, 2.0] if k != HOLD_STEPS // 2 else [5.0, 5.0]]))
    assert not tr2.success[0]


@pytest.mark.parametrize("boat", BOATS)
@pytest.mark.parametrize("method", LOS_METHODS)
def test_every_los_controller_reaches_a_goal_without_flow(method, boat):
    rng = rng_for(11, "los-test", method, boat)
    n = 6
    insts = [sample_task("reach", rng) for _ in range(n)]
    params = np.stack([sample_vehicle(boat, rng).values for _ in range(n)])
    res = run_los(method, [boat] * n, params, [Flow("none", {})] * n, insts, 0.1, 2)
    assert res["success"].all(), res["final_distance"]
    assert np.all(res["final_distance"] < GOAL_RADIUS)
    assert np.all(res["steps"] < 300) and np.all(res["energy"] > 0)
    assert np.all(np.abs(res["actions"]) <= 1.0)
    if boat == "twin":
        assert np.all(res["actions"][..., 2] == 0.0)


def test_runs_are_deterministic_and_oracle_needs_the_flow():
    rng = rng_for(5, "det")
    insts = [sample_task("square", rng) for _ in range(3)]
    params = np.stack([sample_vehicle("triangle", rng).values for _ in range(3)])
    flows = [make_flow("vortex", rng) for _ in range(3)]
    a = run_los("oracle_los", ["triangle"] * 3, params, flows, insts, 0.1, 2)
    b = run_los("oracle_los", ["triangle"] * 3, params, flows, insts, 0.1, 2)
    assert all(np.array_equal(a[k], b[k], equal_nan=True) for k in a)
    ctrl = LOSController("oracle_los", ["twin"], 0.1)
    with pytest.raises(ValueError, match="true local flow"):
        ctrl.act(np.zeros((1, 3)), np.zeros((1, 2)), np.ones((1, 2)))
    with pytest.raises(ValueError, match="unknown LOS method"):
        LOSController("magic_los", ["twin"], 0.1)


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


@pytest.mark.parametrize("boat, task", [("twin", "reach"), ("triangle", "reach"), ("triangle", "zigzag")])
def test_sampling_planner_with_the_true_simulator_solves_tasks(boat, task):
    """The planner and its cost apart from learning: the privileged simulator as the model."""
    from flowmo.plan.planner import CEMPlanner, PlannerSettings
    from flowmo.plan.runner import OraclePredictor, run_planned

    rng = rng_for(2, "oracle", boat, task)
    n = 2
    insts = [sample_task(task, rng) for _ in range(n)]
    params = np.stack([sample_vehicle(boat, rng).values for _ in range(n)])
    flows = [make_flow("uniform", rng) for _ in range(n)]
    settings = PlannerSettings(candidates=64, horizon=30, iterations=3, elites=8)
    predictor = OraclePredictor([boat] * n, params, flows, 0.1, 2, settings.candidates)
    planner = CEMPlanner(settings, np.array([boat == "twin"] * n), rng_for(2, "cem", boat, task))
    res = run_planned(predictor, planner, [boat] * n, params, flows, insts, 0.1, 2, replan_every=5)
    assert res["success"].all(), res["final_distance"]
    assert np.all(np.abs(res["actions"]) <= 1.0)
    if boat == "twin":
        assert np.all(res["actions"][..., 2] == 0.0)


@pytest.fixture(scope="module")
def tiny_models(tmp_path_factory):
    from flowmo.config import REPO_ROOT, load
    from flowmo.data import generate_dataset
    from flowmo.models import MODELS
    from flowmo.train import train

    cfg = load([REPO_ROOT / "config/config.yaml", REPO_ROOT / "config/test.yaml"])
    root = tmp_path_factory.mktemp("plan")
    data = generate_dataset(cfg, "train", root / "train", log=lambda m: None)
    for m in MODELS:
        train(m, cfg, data, root / f"{m}.pt", root / f"{m}.csv", root / "ckpt", log=lambda x: None)
    return cfg, data, root


@pytest.mark.parametrize("name", ["flowmo", "lewm", "rssm", "tdmpc2"])
def test_model_predictor_keeps_embeddings_and_matches_window_encoding(name, tiny_models):
    import torch

    from flowmo.data import load_dataset
    from flowmo.plan.planner import CEMPlanner, PlannerSettings
    from flowmo.plan.predictor import ModelPredictor
    from flowmo.plan.runner import run_planned
    from flowmo.train import load_model
    from flowmo.windows import HISTORY, WindowBatcher

    cfg, data, root = tiny_models
    model, _ = load_model(root / f"{name}.pt", expect_model=name, cfg=cfg)
    ds = load_dataset(data)
    ep, t = 0, 40
    boat = BOATS[int(ds["boat"][ep])]
    pred = ModelPredictor(model, [boat], cfg["render"]["size"])
    pred.observe(ds["states"][ep, t - HISTORY + 1][None])
    for k in range(t - HISTORY + 2, t + 1):
        pred.observe(ds["states"][ep, k][None], ds["actions"][ep, k - 1][None])
    fut = ds["actions"][ep, t:t + 5][None, None]
    b = WindowBatcher(ds, 5, cfg["render"]["size"]).batch(np.array([[ep, t]]), model.offsets)
    with torch.no_grad():
        ref, _ = model(b["frames"], b["index"], b["hist_actions"], b["fut_actions"])
    np.testing.assert_allclose(pred(fut)[0, 0], ref[0].double().numpy(), atol=1e-4)
    # one closed-loop planning episode end to end on the learned model
    rng = rng_for(1, "learned", name)
    inst = [sample_task("reach", rng)]
    params = sample_vehicle("triangle", rng).values[None]
    settings = PlannerSettings(candidates=16, horizon=10, iterations=2, elites=4)
    planner = CEMPlanner(settings, np.array([False]), rng_for(1, "cem", name))
    res = run_planned(ModelPredictor(model, ["triangle"], cfg["render"]["size"]), planner, ["triangle"], params,
                      [Flow("none", {})], inst, 0.1, 2, replan_every=10)
    assert res["steps"][0] > 0 and np.isfinite(res["final_distance"][0])
