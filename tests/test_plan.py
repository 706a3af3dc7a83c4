"""Planning tasks, the task tracker and the LOS reference controllers (flowmo.plan)."""

import copy
import csv

import numpy as np
import pytest
from conftest import assert_order_close, profile, widened

from flowmo.config import default_config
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
    assert np.array_equal(tr.segment_start()[0], [0.0, 0.0]), "the first segment starts at the start pose"
    # the active segment after each step runs from the last goal reached ((0.5, 1) is within the radius of
    # (0, 1), so the fourth step reaches nothing new)
    segment_starts = [[1.0, 0.0], [1.0, 1.0], [0.0, 1.0], [0.0, 1.0], [0.0, 1.0]]
    for p, seg in zip(path, segment_starts):
        tr.update(np.array([p, [2.0 + GOAL_RADIUS * 0.5, 2.0]]))
        assert np.array_equal(tr.segment_start()[0], seg), (p, tr.segment_start()[0])
    assert tr.success[0] and tr.steps[0] == 5, "four corners in order; the last closes the square"
    assert not tr.success[1] and tr.hold[1] == 5
    for _ in range(HOLD_STEPS - 5):
        tr.update(np.array([[0.0, 0.0], [2.0, 2.0]]))
    assert tr.success[1] and tr.steps[1] == HOLD_STEPS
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
    ctrl = LOSController("estimator_los", ["twin"], 0.1)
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


FLOOR_FLOWS = ("uniform", "vortex", "shear")


def _floor_episodes(boat, per_cell):
    """A fixed small set: the default profile's first ``per_cell`` episodes of every task in three flow
    families (the grid's own paired episodes)."""
    from flowmo.plan.cell import grid_episodes

    return grid_episodes(default_config(), boat, TASKS, FLOOR_FLOWS, per_cell)[:3]


#: Successes of each LOS controller on ``_floor_episodes(boat, 4)`` (48 episodes per boat, in three strong
#: families), pinned a few below what they reach (measured: twin PID 36, No-Flow 17, Estimator 44, Oracle 45;
#: triangle PID 47, the others 48).  The calibrated world's pattern (paper/PROTOCOL.md section 15) is pinned
#: too: on the twin, No-Flow LOS, which ignores transport, fails most of these episodes (at most
#: ``NOFLOW_TWIN_CEILING``) and the controllers that correct drift beat it; the triangle never needs to.
LOS_FLOORS = {"twin": {"pid_los": 33, "noflow_los": 14, "estimator_los": 41, "oracle_los": 42},
              "triangle": {"pid_los": 45, "noflow_los": 46, "estimator_los": 46, "oracle_los": 46}}
NOFLOW_TWIN_CEILING = 22


@pytest.mark.parametrize("boat", BOATS)
def test_los_controllers_reach_their_pinned_floor_and_the_oracle_beats_no_flow(boat):
    insts, params, flows = _floor_episodes(boat, 4)
    success = {m: run_los(m, [boat] * len(insts), params, flows, insts, 0.1, 2)["success"] for m in LOS_METHODS}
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

    settings = _settings(candidates=16, horizon=10, iterations=6, elites=4, carry_elites=2)
    planner = CEMPlanner(settings, np.array([False]), rng_for(3, "carry"))
    for _ in range(5):
        best.clear()
        planner.plan(predict, goals, idx, n_goals)
        assert len(best) == 6 and np.all(np.diff(best) <= 1e-12), best
        planner.shift(2)


#: Successes of the shared planner with the true simulator as its model at the default profile's budget
#: (32 x 45 x 3, coloured noise, replanning every 10 steps) on ``_floor_episodes(boat, 1)`` (12 episodes),
#: pinned a little below what it reaches (measured: twin 10 of 12, square 1 of 3; triangle 12 of 12; with the
#: white-noise sampling of plain CEM at 64 x 15 x 2 the twin reached 30 % of the grid's episodes).
PLANNER_FLOORS = {"twin": 9, "triangle": 11}


@pytest.mark.parametrize("boat", BOATS)
def test_sampling_planner_with_the_true_simulator_reaches_its_floor(boat):
    """The planner and its cost apart from learning: the privileged simulator as the model."""
    from flowmo.plan.oracle import run_oracle_planned

    insts, params, flows = _floor_episodes(boat, 1)
    replan_every = default_config()["plan"]["planner"]["replan_every"]
    res = run_oracle_planned(boat, insts, params, flows, _settings(), replan_every, rng_for(2, "floor", boat), 0.1, 2)
    assert res["success"].sum() >= PLANNER_FLOORS[boat], res["success"].reshape(len(TASKS), -1)
    assert np.all(np.abs(res["actions"]) <= 1.0)
    if boat == "twin":
        assert np.all(res["actions"][..., 2] == 0.0)


@pytest.fixture(scope="module")
def tiny_models(workdir):
    """The test profile's config, training data and four trained models, from the workflow run the suite shares."""

    cfg = profile("test")
    return cfg, workdir / "results" / "data" / "train", workdir / "results" / "models"


@pytest.mark.parametrize("name", ["flowmo", "lewm", "rssm", "tdmpc2"])
def test_model_predictor_keeps_embeddings_and_matches_window_encoding(name, tiny_models):
    import torch

    from flowmo.data import load_dataset
    from flowmo.plan.planner import CEMPlanner
    from flowmo.plan.predictor import ModelPredictor
    from flowmo.plan.runner import run_planned
    from flowmo.render import hull_scale_for
    from flowmo.train import load_model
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
    # one closed-loop planning episode end to end on the learned model
    rng = rng_for(1, "learned", name)
    inst = [sample_task("reach", rng)]
    params = sample_vehicle("triangle", rng).values[None]
    settings = _settings(candidates=16, horizon=10, iterations=2, elites=4)
    planner = CEMPlanner(settings, np.array([False]), rng_for(1, "cem", name))
    res = run_planned(ModelPredictor(model, ["triangle"], cfg["render"]["size"]), planner, ["triangle"], params,
                      [Flow("none", {})], inst, 0.1, 2, replan_every=10)
    assert res["steps"][0] > 0 and np.isfinite(res["final_distance"][0])


# ---- cells of the planning grid ---------------------------------------------------------------------------

def _settings(**budget):
    """The default profile's planner settings with ``budget`` changed."""
    from flowmo.plan.cell import planner_settings

    return planner_settings({**default_config()["plan"]["planner"], **budget})[0]


def _plan_cfg(**planner):

    cfg = profile("test")
    cfg["plan"]["episodes"] = 3
    cfg["plan"]["planner"].update(planner)
    return cfg


def test_cell_episodes_are_the_same_for_every_method_and_prefix_stable():
    from flowmo.plan.cell import cell_episodes

    cfg = _plan_cfg()
    a_inst, a_par, a_flow = cell_episodes(cfg, "twin", "square", "vortex", 3)
    b_inst, b_par, b_flow = cell_episodes(cfg, "twin", "square", "vortex", 5)
    assert np.array_equal(a_par, b_par[:3])
    for x, y, fx, fy in zip(a_inst, b_inst, a_flow, b_flow):
        assert np.array_equal(x.goals, y.goals) and np.array_equal(x.start, y.start)
        assert all(np.array_equal(fx.params[k], fy.params[k]) for k in fx.params)
    other, _, _ = cell_episodes(cfg, "twin", "square", "shear", 3)
    assert not np.array_equal(other[0].start, a_inst[0].start), "another cell, other episodes"
    from flowmo.plan.cell import run_cell

    r1 = run_cell(cfg, "pid_los", "twin", "square", "vortex", log=lambda m: None)
    r2 = run_cell(cfg, "oracle_los", "twin", "square", "vortex", log=lambda m: None)
    assert np.array_equal(r1["poses"][:, 0], r2["poses"][:, 0])
    assert not np.array_equal(r1["actions"], r2["actions"])


def test_los_cell_rerun_is_byte_identical_and_never_imports_torch(tmp_path):
    import subprocess
    import sys

    import yaml

    from flowmo.stages import job_config

    cfg = _plan_cfg()
    cfg["plan"]["episodes"] = 2
    (tmp_path / "profile.yaml").write_text(yaml.safe_dump(cfg))
    args = ["plan-cell-los", "--method", "estimator_los", "--boat", "triangle", "--task", "zigzag", "--flow",
            "shear", "--configfile", str(tmp_path / "profile.yaml")]
    code = ("import sys; from flowmo.cli import main; rc = main(sys.argv[1:]); "
            "assert 'torch' not in sys.modules, 'a LOS cell imported torch'; sys.exit(rc)")
    outs = []
    for k in range(2):
        out = [f"--out=csv={tmp_path}/{k}.csv", f"--out=trajectories={tmp_path}/{k}.npz"]
        proc = subprocess.run([sys.executable, "-c", code, *args, *out], capture_output=True, text=True)
        assert proc.returncode == 0, proc.stderr
        outs.append(((tmp_path / f"{k}.csv").read_bytes(), (tmp_path / f"{k}.npz").read_bytes()))
    assert outs[0] == outs[1]
    rows = outs[0][0].decode().splitlines()
    assert rows[0] == "method,boat,task,flow,episode,success,final_distance,energy,steps" and len(rows) == 3
    job = job_config(cfg, "plan_cell_los", method="estimator_los", boat="triangle", task="zigzag", flow="shear")
    assert job["plan"] == {"episodes": 2} and set(job) == {"seed", "sim", "plan"}, "a LOS cell reads no planner"


def test_learned_cell_end_to_end_is_byte_identical(tiny_models, tmp_path):
    from flowmo.plan.cell import load_trajectories, write_cell

    cfg, data, root = tiny_models
    cfg = dict(cfg, plan=dict(cfg["plan"], episodes=2))
    outs = []
    for k in range(2):
        res = write_cell(cfg, "flowmo", "twin", "reach", "uniform", tmp_path / f"{k}.csv", tmp_path / f"{k}.npz",
                         model_file=root / "flowmo.pt", log=lambda m: None)
        outs.append(((tmp_path / f"{k}.csv").read_bytes(), (tmp_path / f"{k}.npz").read_bytes()))
    assert outs[0] == outs[1]
    tr = load_trajectories(tmp_path / "0.npz")
    assert tr["poses"].shape == (2, 301, 3) and np.array_equal(tr["steps"], res["steps"])
    assert np.all(tr["actions"][..., 2] == 0.0), "the twin's third command is held at 0"
    assert np.all(np.abs(tr["actions"]) <= 1.0)
    n = res["steps"]
    assert all(np.isfinite(tr["poses"][i, : n[i] + 1]).all() and np.isnan(tr["poses"][i, n[i] + 1:]).all()
               for i in range(2))


def test_cells_refuse_bad_requests(tmp_path):
    from flowmo.plan.cell import PlanError, load_trajectories, run_cell

    cfg = _plan_cfg()
    with pytest.raises(PlanError, match="unknown method"):
        run_cell(cfg, "mpc", "twin", "reach", "none")
    with pytest.raises(PlanError, match="unknown flow family"):
        run_cell(cfg, "pid_los", "twin", "reach", "tidal")
    with pytest.raises(PlanError, match="needs its trained model"):
        run_cell(cfg, "flowmo", "twin", "reach", "none")
    with pytest.raises(PlanError, match="takes no model file"):
        run_cell(cfg, "pid_los", "twin", "reach", "none", model_file="x.pt")
    (tmp_path / "bad.npz").write_bytes(b"PK\x03\x04 not really")
    with pytest.raises(PlanError, match="not a readable trajectories file"):
        load_trajectories(tmp_path / "bad.npz")


def test_planner_config_is_checked():
    from flowmo.config import ConfigError, validate

    cfg = _plan_cfg(elites=9)
    with pytest.raises(ConfigError, match="plan.planner.elites"):
        validate(cfg)
    cfg = _plan_cfg(replan_every=6)
    with pytest.raises(ConfigError, match="plan.planner.replan_every"):
        validate(cfg)
    cfg = _plan_cfg(carry_elites=3)  # of 2 elites
    with pytest.raises(ConfigError, match="plan.planner.carry_elites"):
        validate(cfg)
    cfg = _plan_cfg()
    cfg["plan"]["overrides"] = {"lewm": {"candidates": 1}}
    with pytest.raises(ConfigError, match="plan.overrides.lewm"):
        validate(cfg)
    cfg["plan"]["overrides"] = {"lewm": {"candidates": 4}}
    with pytest.raises(ConfigError, match="plan.overrides.lewm.elites"):
        validate(dict(cfg, plan=dict(cfg["plan"], planner=dict(cfg["plan"]["planner"], elites=6))))
    from flowmo.stages import job_config

    def candidates(method):
        return job_config(cfg, "plan_cell_learned", method=method, boat="twin", task="reach",
                          flow="none")["plan"]["planner"]["candidates"]

    assert candidates("lewm") == 4 and candidates("flowmo") == 8
    cfg = _plan_cfg()
    cfg["plan"]["tasks"] = ["reach", "slalom"]
    with pytest.raises(ConfigError, match="plan.tasks"):
        validate(cfg)


def _cell_file(path, method, boat, task, flow, outcomes):
    lines = ["method,boat,task,flow,episode,success,final_distance,energy,steps"]
    for i, (ok, dist, energy, steps) in enumerate(outcomes):
        lines.append(f"{method},{boat},{task},{flow},{i},{ok},{dist},{energy},{steps}")
    path.write_text("\n".join(lines) + "\n")
    return path


def test_summary_holds_the_papers_quantities(tmp_path):

    from flowmo.plan.cell import PlanError, summarize

    files = [
        _cell_file(tmp_path / "a.csv", "flowmo", "twin", "reach", "none", [(1, 0.5, 10, 100), (0, 3.0, 50, 300)]),
        _cell_file(tmp_path / "b.csv", "flowmo", "twin", "square", "none", [(1, 0.4, 30, 200), (1, 0.6, 20, 400)]),
        _cell_file(tmp_path / "c.csv", "flowmo", "twin", "reach", "vortex", [(0, 2.0, 40, 300), (0, 4.0, 40, 300)]),
        _cell_file(tmp_path / "d.csv", "pid_los", "twin", "reach", "none", [(1, 0.1, 5, 50), (1, 0.2, 7, 70)]),
    ]
    summarize(*files[::-1], summary=tmp_path / "summary.csv", episodes=tmp_path / "episodes.csv")
    rows = {(r["method"], r["boat"], r["task"], r["flow"]): r
            for r in csv.DictReader(open(tmp_path / "summary.csv"))}
    eps = list(csv.DictReader(open(tmp_path / "episodes.csv")))  # every episode once, in the grid's order
    assert [(r["method"], r["task"], r["flow"], r["final_distance"]) for r in eps][:3] == [
        ("flowmo", "reach", "none", "0.5"), ("flowmo", "reach", "none", "3.0"), ("flowmo", "reach", "vortex", "2.0")]
    assert len(eps) == 8 and eps[-1]["method"] == "pid_los"
    top = rows[("flowmo", "twin", "all", "all")]
    assert top["episodes"] == "6" and top["successes"] == "3" and float(top["success_pct"]) == 50.0
    assert float(top["final_distance"]) == pytest.approx(np.mean([0.5, 3.0, 0.4, 0.6, 2.0, 4.0]))
    assert float(top["energy"]) == pytest.approx(20.0), "energy over successful episodes only"
    assert float(top["steps"]) == pytest.approx(700 / 3, abs=0.005)
    assert float(rows[("flowmo", "twin", "all", "vortex")]["failure_pct"]) == 100.0
    assert rows[("flowmo", "twin", "all", "vortex")]["energy"] == "", "no successes: no energy"
    assert float(rows[("flowmo", "twin", "all", "none")]["failure_pct"]) == 25.0
    assert float(rows[("flowmo", "twin", "reach", "all")]["success_pct"]) == 25.0
    assert float(rows[("pid_los", "twin", "all", "all")]["success_pct"]) == 100.0
    order = [k[0] for k in rows]
    assert order.index("pid_los") > order.index("flowmo"), "learned planners first, as in the paper"
    (tmp_path / "junk.csv").write_text("a,b\n1,2\n")
    with pytest.raises(PlanError, match="not a planning cell CSV"):
        summarize(*files, tmp_path / "junk.csv", summary=tmp_path / "s2.csv")
    with pytest.raises(PlanError, match="appears twice"):
        summarize(*files, files[0], summary=tmp_path / "s3.csv")


def test_los_calibration_from_the_grid_cells_counts_every_episode_once_and_bins_by_flow_strength(tmp_path):
    """The calibration table and its figure from LOS cells: totals equal the cells', every episode lands in one
    task, one family and one strength bin, intervals are Wilson's, and a planted strength rule comes back."""
    from flowmo.figures.los_calibration import build
    from flowmo.plan.calibration import STRENGTH_BINS, calibration_rows, flow_strength, write_los_calibration
    from flowmo.plan.cell import PlanError, cell_episodes, summarize, write_cell
    from flowmo.stats import wilson

    cfg = default_config()
    cfg["plan"]["episodes"] = 3
    cells = []
    for m in ("noflow_los", "oracle_los"):
        for task in ("reach", "zigzag"):
            for flow in ("uniform", "vortex"):
                cell = tmp_path / m / f"{task}-{flow}.csv"
                write_cell(cfg, m, "twin", task, flow, cell, tmp_path / m / f"{task}-{flow}.npz", log=lambda s: None)
                cells.append(cell)
    out = tmp_path / "calibration.csv"
    summarize(*cells, summary=tmp_path / "summary.csv")
    write_los_calibration(*cells, cfg=cfg, summary=tmp_path / "summary.csv", calibration=out)
    rows = list(csv.DictReader(open(out)))
    for m in ("noflow_los", "oracle_los"):
        mine = [r for r in rows if r["method"] == m]
        whole = next(r for r in mine if r["group"] == "all")
        k = sum(int(r["success"]) for c in cells if f"/{m}/" in str(c) for r in csv.DictReader(open(c)))
        assert (int(whole["episodes"]), int(whole["successes"])) == (12, k)
        lo, hi = wilson(k, 12)
        assert (float(whole["lo_pct"]), float(whole["hi_pct"])) == (round(100 * lo, 2), round(100 * hi, 2))
        for group in ("task", "flow", "strength"):
            assert sum(int(r["episodes"]) for r in mine if r["group"] == group) == 12, group
    # a planted rule: success exactly where the flow is weaker than 0.3 of the top speed
    _, params, flows = cell_episodes(cfg, "twin", "reach", "vortex", 40)
    strength = flow_strength("twin", params, flows)
    n = len(flows)
    got = calibration_rows("twin", "pid_los", strength < 0.3, np.ones(n), np.ones(n), np.ones(n),
                           np.array(["reach"] * n), np.array(["vortex"] * n), strength)
    by_bin = {r[3]: float(r[6]) for r in got if r[2] == "strength"}
    assert all(v == (100.0 if float(b[:3]) < 0.3 else 0.0) for b, v in by_bin.items()), by_bin
    assert len(by_bin) >= 3 and len(STRENGTH_BINS) - 1 >= len(by_bin)
    build(out, tmp_path / "a.pdf", tmp_path / "a.png")
    build(out, tmp_path / "b.pdf", tmp_path / "b.png")
    assert (tmp_path / "a.pdf").read_bytes() == (tmp_path / "b.pdf").read_bytes()
    with pytest.raises(PlanError, match="do not cover"):
        write_los_calibration(*cells[:-1], cfg=cfg, summary=tmp_path / "summary.csv", calibration=tmp_path / "x.csv")
    summarize(*cells[:4], summary=tmp_path / "other.csv")  # a summary of other cells is refused
    with pytest.raises(PlanError, match="not of these cells"):
        write_los_calibration(*cells, cfg=cfg, summary=tmp_path / "other.csv", calibration=tmp_path / "y.csv")


def test_failure_by_strength_bins_every_methods_episodes_by_their_own_flows_strength(tmp_path):
    """Every grid episode gets its cell's own flow strength (the episodes drawn again, as the cells drew them),
    each (method, boat) lands once in the bins with Wilson intervals on its failures, a method that missed an
    episode is refused, and the figure rebuilds byte-identically."""
    from flowmo.figures.failure_by_strength import build
    from flowmo.io import write_csv
    from flowmo.plan.calibration import STRENGTH_BINS, flow_strength, write_failure_by_strength
    from flowmo.plan.cell import CSV_COLUMNS, PlanError, cell_episodes
    from flowmo.stats import wilson

    cfg = default_config()
    cfg["plan"]["episodes"] = 6
    rows, truth = [], {}
    for b in ("twin", "triangle"):
        for task, flow in (("reach", "none"), ("reach", "vortex"), ("square", "shear")):
            _, params, flows = cell_episodes(cfg, b, task, flow)
            for i, s in enumerate(flow_strength(b, params, flows)):
                truth[(b, task, flow, i)] = s
                for m in ("flowmo", "pid_los"):
                    ok = int(s < 0.3) if m == "flowmo" else 1  # planted: FlowMo-WM fails exactly from 0.3 on
                    rows.append([m, b, task, flow, i, ok, 0.5, 100.0, 50])
    episodes = tmp_path / "episodes.csv"
    write_csv(episodes, CSV_COLUMNS, rows)
    write_failure_by_strength(cfg, episodes, tmp_path / "strength.csv", tmp_path / "table.csv")
    got = {(r["boat"], r["task"], r["flow"], int(r["episode"])): float(r["strength"])
           for r in csv.DictReader(open(tmp_path / "strength.csv"))}
    assert got.keys() == truth.keys() and all(abs(got[k] - truth[k]) < 1e-6 for k in truth)
    assert all(v == 0 for k, v in got.items() if k[2] == "none"), "still water has no strength"
    table = list(csv.DictReader(open(tmp_path / "table.csv")))
    for m in ("flowmo", "pid_los"):
        for b in ("twin", "triangle"):
            mine = [r for r in table if (r["method"], r["boat"]) == (m, b)]
            assert sum(int(r["episodes"]) for r in mine) == 18 and len(mine) <= len(STRENGTH_BINS) - 1
            for r in mine:
                k, n = int(r["failures"]), int(r["episodes"])
                lo, hi = wilson(k, n)
                assert (float(r["lo_pct"]), float(r["hi_pct"])) == (round(100 * lo, 2), round(100 * hi, 2))
                expect = 0.0 if m == "pid_los" else (100.0 if float(r["bin"][:3]) >= 0.3 else 0.0)
                assert float(r["failure_pct"]) == expect, r
    build(tmp_path / "table.csv", tmp_path / "a.pdf", tmp_path / "a.png")
    build(tmp_path / "table.csv", tmp_path / "b.pdf", tmp_path / "b.png")
    assert (tmp_path / "a.pdf").read_bytes() == (tmp_path / "b.pdf").read_bytes()
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    write_csv(episodes, CSV_COLUMNS, rows[:-1])
    with pytest.raises(PlanError, match="did not meet every episode"):
        write_failure_by_strength(cfg, episodes, tmp_path / "s2.csv", tmp_path / "t2.csv")
