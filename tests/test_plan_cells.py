"""Cells of the planning grid (flowmo.plan.cell): their episodes, byte-identical reruns, refusals, the
summary, the LOS calibration and the failure by flow strength."""

import csv

import numpy as np
import pytest
from conftest import profile

from flowmo.config import default_config
from flowmo.names import MODELS
from flowmo.sim import BOATS

# ---- cells of the planning grid ---------------------------------------------------------------------------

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


def test_validation_planning_episodes_are_none_of_the_grids():
    from flowmo.plan.cell import PlanError, cell_episodes, run_learned_cells

    cfg = _plan_cfg()
    grid, grid_par, _ = cell_episodes(cfg, "triangle", "reach", "uniform", 3)
    val, val_par, _ = cell_episodes(cfg, "triangle", "reach", "uniform", 3, episodes="validation")
    assert not np.any([np.allclose(a, b) for a in grid_par for b in val_par]), "no physical draw is shared"
    assert not any(np.allclose(a.start, b.start) for a in grid for b in val)
    again, _, _ = cell_episodes(cfg, "triangle", "reach", "uniform", 2, episodes="validation")
    assert all(np.array_equal(a.goals, b.goals) for a, b in zip(again, val)), "prefix-stable, as the grid's"
    with pytest.raises(PlanError, match="namespace"):
        run_learned_cells(cfg, "flowmo", "triangle", "reach", ["uniform"], "model.pt", episodes="test")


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
    assert set(job["plan"]) == {"episodes", "los"} and set(job) == {"seed", "sim", "plan"}, \
        "a LOS cell reads its episodes and the LOS settings, no planner"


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


def test_cells_planned_together_equal_the_per_cell_jobs(tiny_models, tmp_path):
    """One job planning a learned method's cells of every family together (plan.group_flows) gives each cell the
    success of the workflow's own per-cell job, and where the batched products' float order leaves a trajectory
    unchanged, the same bytes; it writes every cell's files."""
    from flowmo.plan.cell import load_trajectories, write_learned_cells

    cfg, data, root = tiny_models
    flows = cfg["plan"]["flows"]
    for method in MODELS:
        for boat in BOATS:
            task = cfg["plan"]["tasks"][0]
            out = tmp_path / method / boat
            got = write_learned_cells(cfg, method, boat, task, root / f"{method}.pt", out, log=lambda m: None)
            assert sorted(got) == sorted(flows)
            for flow in flows:
                per_cell = root.parent / "plan" / method / boat / task / flow
                want = load_trajectories(per_cell.with_suffix(".trajectories.npz"))
                mine = load_trajectories(out / f"{flow}.trajectories.npz")
                assert np.array_equal(mine["success"], want["success"]), (method, boat, flow)
                if (out / f"{flow}.trajectories.npz").read_bytes() == per_cell.with_suffix(".trajectories.npz") \
                        .read_bytes():
                    assert (out / f"{flow}.csv").read_bytes() == per_cell.with_suffix(".csv").read_bytes()


def test_a_ceiling_cell_is_the_shared_planner_over_the_true_simulator_on_the_cells_first_episodes(tmp_path):
    """A cell of the planner's ceiling runs the first ``plan.ceiling.episodes`` of the cell's own episodes (all of
    them where that is null), exactly as the planner over the true simulator would, and reruns byte for byte."""
    from flowmo.plan.cell import cell_episodes, planner_settings, run_cell, write_cell
    from flowmo.plan.oracle import run_oracle_planned
    from flowmo.seeding import rng_for

    cfg = _plan_cfg()
    assert cfg["plan"]["ceiling"]["episodes"] is None
    whole = run_cell(cfg, "ceiling", "twin", "reach", "uniform", log=lambda m: None)
    assert len(whole["success"]) == 3
    cfg["plan"]["ceiling"]["episodes"] = 2
    capped = run_cell(cfg, "ceiling", "twin", "reach", "uniform", log=lambda m: None)
    insts, params, flows = cell_episodes(cfg, "twin", "reach", "uniform", 2)
    settings, every = planner_settings(cfg["plan"]["planner"])
    direct = run_oracle_planned("twin", insts, params, flows, settings, every,
                                rng_for(cfg["seed"], "planner", "ceiling", "twin", "reach", "uniform"),
                                cfg["sim"]["dt"], cfg["sim"]["substeps"])
    for key in ("success", "final_distance", "energy", "steps", "actions"):
        assert np.array_equal(capped[key], direct[key]), key
    los = run_cell(cfg, "pid_los", "twin", "reach", "uniform", log=lambda m: None)
    assert np.array_equal(capped["poses"][:, 0], los["poses"][:2, 0]), "the grid's own starts"
    for k in range(2):
        write_cell(cfg, "ceiling", "twin", "reach", "uniform", tmp_path / f"{k}.csv", tmp_path / f"{k}.npz",
                   log=lambda m: None)
    assert (tmp_path / "0.csv").read_bytes() == (tmp_path / "1.csv").read_bytes()
    assert (tmp_path / "0.npz").read_bytes() == (tmp_path / "1.npz").read_bytes()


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
    with pytest.raises(PlanError, match="over the true simulator and takes no model file"):
        run_cell(cfg, "ceiling", "twin", "reach", "none", model_file="x.pt")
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
    episodes, ceiling = tmp_path / "episodes.csv", tmp_path / "ceiling.csv"
    write_csv(episodes, CSV_COLUMNS, rows)
    # the planner's ceiling on the first half of each cell's episodes, failing exactly from 0.4 on
    ceiling_rows = [["ceiling", *k, int(s < 0.4), 0.5, 100.0, 50] for k, s in truth.items() if k[3] < 3]
    write_csv(ceiling, CSV_COLUMNS, ceiling_rows)
    write_failure_by_strength(cfg, episodes, tmp_path / "strength.csv", tmp_path / "table.csv", ceiling)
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
    for b in ("twin", "triangle"):
        mine = [r for r in table if (r["method"], r["boat"]) == ("ceiling", b)]
        assert sum(int(r["episodes"]) for r in mine) == 9, "the ceiling's own episodes, the first 3 of each cell"
        assert all(float(r["failure_pct"]) == (100.0 if float(r["bin"][:3]) >= 0.4 else 0.0) for r in mine)
        of_boat = [r["method"] for r in table if r["boat"] == b]
        assert of_boat[-len(mine):] == ["ceiling"] * len(mine), "the ceiling's rows after the methods'"
    write_failure_by_strength(cfg, episodes, tmp_path / "strength2.csv", tmp_path / "table2.csv")
    without = list(csv.DictReader(open(tmp_path / "table2.csv")))
    assert without == [r for r in table if r["method"] != "ceiling"], "the methods' rows as without the ceiling"
    build(tmp_path / "table.csv", tmp_path / "a.pdf", tmp_path / "a.png")
    build(tmp_path / "table.csv", tmp_path / "b.pdf", tmp_path / "b.png")
    assert (tmp_path / "a.pdf").read_bytes() == (tmp_path / "b.pdf").read_bytes()
    assert (tmp_path / "a.png").read_bytes() == (tmp_path / "b.png").read_bytes()
    write_csv(episodes, CSV_COLUMNS, rows[:-1])
    with pytest.raises(PlanError, match="did not meet every episode"):
        write_failure_by_strength(cfg, episodes, tmp_path / "s2.csv", tmp_path / "t2.csv")
    write_csv(episodes, CSV_COLUMNS, rows)
    write_csv(ceiling, CSV_COLUMNS, ceiling_rows + [["ceiling", "twin", "reach", "none", 6, 1, 0.5, 100.0, 50]])
    with pytest.raises(PlanError, match="ceiling on the twin has episodes that are not the grid's"):
        write_failure_by_strength(cfg, episodes, tmp_path / "s3.csv", tmp_path / "t3.csv", ceiling)
    write_csv(ceiling, CSV_COLUMNS, [["pid_los", *r[1:]] for r in ceiling_rows])
    with pytest.raises(PlanError, match="not a diagnostic"):
        write_failure_by_strength(cfg, episodes, tmp_path / "s4.csv", tmp_path / "t4.csv", ceiling)
