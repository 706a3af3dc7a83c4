"""The one sampling planner of the learned methods (flowmo.plan.planner) and the model predictor it
plans through (flowmo.plan.predictor)."""

import copy

import numpy as np
import pytest
from conftest import assert_order_close, floor_episodes, planner_settings_with, widened

from flowmo.config import default_config
from flowmo.names import MODELS
from flowmo.plan.tasks import TASKS, sample_task
from flowmo.seeding import rng_for
from flowmo.sim import BOATS, Flow, sample_vehicle


def test_coloured_noise_has_unit_variance_and_holds_commands_along_the_horizon():
    from flowmo.plan.planner import coloured_noise

    for hp in (15, 44, 45):  # even and odd horizons (the Nyquist coefficient)
        x = coloured_noise(np.random.default_rng(hp), (4000, 8, hp, 3), 2.0)
        np.testing.assert_allclose(x.std(axis=(0, 1, 3)), 1.0, atol=0.03)  # every step, the exact scale
        lag1 = np.corrcoef(x[:, :, :-1].ravel(), x[:, :, 1:].ravel())[0, 1]
        assert lag1 > 0.7, f"beta = 2 noise must hold a command over several steps: lag-1 correlation {lag1}"
        assert abs(np.corrcoef(x[..., 0].ravel(), x[..., 1].ravel())[0, 1]) < 0.02, "commands independent"
        assert abs(x.mean()) < 0.02
    white = coloured_noise(np.random.default_rng(0), (64, 15, 3), 0.0)
    np.testing.assert_array_equal(white, np.random.default_rng(0).standard_normal((64, 15, 3)))


def test_carried_elites_keep_a_rounds_best_sequence():
    """With the best sequences carried from round to round, the best cost of a decision never rises."""
    from flowmo.plan.planner import CEMPlanner, route_cost
    from flowmo.sim import WORKSPACE

    goals, idx, n_goals = np.array([[[8.0, 8.0]]]), np.array([0]), np.array([1])
    best = []

    def predict(cand):  # a toy model: the position integrates the first two commands
        pos = 5.0 + 0.2 * np.cumsum(cand[..., :2], axis=2)
        poses = np.concatenate([np.full(cand.shape[:2] + (1, 2), 5.0), pos], axis=2) / WORKSPACE
        cost = route_cost(poses[:, :, 1:] * WORKSPACE, goals, idx, n_goals) + 0.01 * (cand ** 2).sum(axis=(2, 3))
        best.append(cost.min())
        return np.concatenate([poses, np.zeros(poses.shape[:3] + (2,))], axis=-1)

    settings = planner_settings_with(candidates=16, horizon=10, iterations=6, elites=4, carry_elites=2)
    planner = CEMPlanner(settings, np.array([False]), rng_for(3, "carry"))
    for _ in range(5):
        best.clear()
        planner.plan(predict, goals, idx, n_goals)
        assert len(best) == 6 and np.all(np.diff(best) <= 1e-12), best
        planner.shift(2)


def test_cells_planned_together_draw_what_each_cell_draws_alone():
    """A planner over several cells' episodes, each block of episodes with its own cell's generator, makes each
    cell's draws and plans as that cell's own planner does (the toy model treats each episode alone); blocks
    that do not cover the episodes are refused."""
    from flowmo.plan.planner import CEMPlanner
    from flowmo.sim import WORKSPACE

    def predict(cand):
        pos = 5.0 + 0.2 * np.cumsum(cand[..., :2], axis=2)
        return np.concatenate([np.concatenate([np.full(cand.shape[:2] + (1, 2), 5.0), pos], axis=2) / WORKSPACE,
                               np.zeros(cand.shape[:2] + (cand.shape[2] + 1, 2))], axis=-1)

    settings = planner_settings_with(candidates=16, horizon=10, iterations=3, elites=4, carry_elites=2)
    goals = np.array([[[8.0, 8.0]], [[2.0, 7.0]], [[6.0, 1.0]]])
    idx, n_goals, twin = np.zeros(3, int), np.ones(3, int), np.array([True, False, False])
    alone = [CEMPlanner(settings, twin[:1], rng_for(5, "cell", "a")),
             CEMPlanner(settings, twin[1:], rng_for(5, "cell", "b"))]
    together = CEMPlanner(settings, twin, [(rng_for(5, "cell", "a"), 1), (rng_for(5, "cell", "b"), 2)])
    for _ in range(3):
        got = together.plan(predict, goals, idx, n_goals)
        want = np.concatenate([alone[0].plan(predict, goals[:1], idx[:1], n_goals[:1]),
                               alone[1].plan(predict, goals[1:], idx[1:], n_goals[1:])])
        np.testing.assert_array_equal(got, want)
        for p in (together, *alone):
            p.shift(2)
    assert np.all(got[0, :, 2] == 0.0) and np.any(got[1:, :, 2] != 0.0), "the twin's block keeps its third command at 0"
    # planning the running episodes only: theirs as before, a stopped one's mean kept, no draw changed
    def rows_predict(cand, rows=None):
        assert rows is None or len(rows) == len(cand)
        return predict(cand)

    whole = CEMPlanner(settings, twin, rng_for(6, "cell"))
    part = CEMPlanner(settings, twin, rng_for(6, "cell"))
    live = np.array([True, False, True])
    first = part.plan(rows_predict, goals, idx, n_goals).copy()
    whole.plan(rows_predict, goals, idx, n_goals)
    got, want = part.plan(rows_predict, goals, idx, n_goals, live), whole.plan(rows_predict, goals, idx, n_goals)
    np.testing.assert_array_equal(got[live], want[live])
    np.testing.assert_array_equal(got[1], first[1])
    assert not np.array_equal(want[1], first[1])
    with pytest.raises(ValueError, match="cover 2 episodes, not its 3"):
        CEMPlanner(settings, twin, [(rng_for(5, "cell", "a"), 1), (rng_for(5, "cell", "b"), 1)])


#: Successes of the shared planner with the true simulator as its model at the default profile's budget
#: (32 x 45 x 3, coloured noise, at its replanning interval: 5 steps, 10 when the floors were set) on
#: ``floor_episodes(boat, 1)`` (12 episodes), pinned a little below what it reaches (measured at 10: twin 10
#: of 12, square 1 of 3; triangle 12 of 12; with the white-noise sampling of plain CEM at 64 x 15 x 2 the
#: twin reached 30 % of the grid's episodes).
PLANNER_FLOORS = {"twin": 9, "triangle": 11}


@pytest.mark.parametrize("boat", BOATS)
def test_sampling_planner_with_the_true_simulator_reaches_its_floor(boat):
    """The planner and its cost apart from learning: the privileged simulator as the model."""
    from flowmo.plan.oracle import run_oracle_planned

    insts, params, flows = floor_episodes(boat, 1)
    replan_every = default_config()["plan"]["planner"]["replan_every"]
    res = run_oracle_planned(boat, insts, params, flows, planner_settings_with(), replan_every,
                             rng_for(2, "floor", boat), 0.1, 2)
    assert res["success"].sum() >= PLANNER_FLOORS[boat], res["success"].reshape(len(TASKS), -1)
    assert np.all(np.abs(res["actions"]) <= 1.0)
    if boat == "twin":
        assert np.all(res["actions"][..., 2] == 0.0)


@pytest.mark.parametrize("name", MODELS)
def test_model_predictor_keeps_embeddings_and_matches_window_encoding(name, tiny_models):
    import torch

    from flowmo.checkpoints import load_model
    from flowmo.data import load_dataset
    from flowmo.plan.planner import CEMPlanner
    from flowmo.plan.predictor import ModelPredictor
    from flowmo.plan.runner import run_planned
    from flowmo.render import hull_scale_for
    from flowmo.windows import HISTORY, WindowBatcher

    cfg, data, root = tiny_models
    model, _ = load_model(root / f"{name}.pt", expect_model=name, cfg=cfg)
    ds = load_dataset(data)
    ep, t = 0, 40
    boat = BOATS[int(ds["boat"][ep])]
    hull = hull_scale_for(cfg["render"])  # the frames as the model was trained on them
    pred = ModelPredictor(model, [boat], cfg["render"]["size"], hull_scale=hull)
    # from frame t - 32 on, so the 32 actions the predictor holds are a_{t-32..t-1}, the window's history
    # actions (the first observed frame, t - 32, has no action before it and leaves the history)
    pred.observe(ds["states"][ep, t - HISTORY][None])
    for k in range(t - HISTORY + 1, t + 1):
        pred.observe(ds["states"][ep, k][None], ds["actions"][ep, k - 1][None])
    fut = ds["actions"][ep, t:t + 5][None, None]
    b = WindowBatcher(ds, 5, cfg["render"]["size"], hull_scale=hull).batch(np.array([[ep, t]]), model.offsets)
    wide = widened(b)
    with torch.no_grad():  # the window's forward pass, in float32 and, as the exact reference, in float64
        ref, _ = model(b["frames"], b["index"], b["hist_actions"], b["fut_actions"])
        exact, _ = copy.deepcopy(model).double()(wide["frames"], wide["index"], wide["hist_actions"],
                                                 wide["fut_actions"])
    assert_order_close(pred(fut)[0, 0], ref[0], exact[0], f"{name}: the predictor's poses")
    # asked for some episodes' rows only (the running ones), it predicts what it predicts for them in the batch
    two = ModelPredictor(model, [boat, boat], cfg["render"]["size"], hull_scale=hull)
    two.observe(np.stack([ds["states"][ep, t], ds["states"][ep, t - 10]]))
    cand = np.concatenate([fut, fut[..., ::-1, :]])
    np.testing.assert_allclose(two(cand[1:], rows=np.array([1])), two(cand)[1:], rtol=1e-4, atol=1e-5)
    # one closed-loop planning episode end to end on the learned model
    rng = rng_for(1, "learned", name)
    inst = [sample_task("reach", rng)]
    params = sample_vehicle("triangle", rng).values[None]
    settings = planner_settings_with(candidates=16, horizon=10, iterations=2, elites=4)
    planner = CEMPlanner(settings, np.array([False]), rng_for(1, "cem", name))
    res = run_planned(ModelPredictor(model, ["triangle"], cfg["render"]["size"]), planner, ["triangle"], params,
                      [Flow("none", {})], inst, 0.1, 2, replan_every=10)
    assert res["steps"][0] > 0 and np.isfinite(res["final_distance"][0])
