"""Tables and figures on a small synthetic results set (the claims check and the paper's numbers:
tests/test_claims.py)."""

import csv

import numpy as np
import pytest
from conftest import profile

from flowmo.config import REPO_ROOT
from flowmo.names import METHODS, MODELS

FLOWS = ("none", "uniform", "vortex")
TASKS = ("reach", "square")


def _write(path, header, rows):
    path.parent.mkdir(parents=True, exist_ok=True)
    with open(path, "w", newline="") as f:
        w = csv.writer(f, lineterminator="\n")
        w.writerow(header)
        w.writerows(rows)
    return path


def synthetic_results(root, flowmo_pos=(0.15, 0.34), shuffled=(0.56, 1.1), flowmo_success=0.9):
    """A results tree with planted values: FlowMo-WM best unless told otherwise."""
    from flowmo.plan.cell import summarize

    rng = np.random.default_rng(0)
    pos = {"flowmo": flowmo_pos, "lewm": (0.25, 0.5), "rssm": (0.3, 0.43), "tdmpc2": (0.22, 0.6)}
    rows = []
    for m in MODELS:
        for h in range(1, 61):
            p = pos[m][0] + (pos[m][1] - pos[m][0]) * max(h - 20, 0) / 40 if h >= 20 else pos[m][0] * h / 20
            rows.append([m, h, "position", f"{p:.6f}", f"{0.9 * p:.6f}", f"{1.1 * p:.6f}"])
            rows.append([m, h, "heading", f"{p / 3:.6f}", f"{0.9 * p / 3:.6f}", f"{1.1 * p / 3:.6f}"])
    pred = _write(root / "eval/prediction.csv", ["model", "h", "metric", "mean", "lo", "hi"], rows)
    summ = _write(root / "eval/prediction_summary.csv", ["model", "pos@20", "pos@60", "heading@60"],
                  [[m, pos[m][0], pos[m][1], pos[m][1] / 3] for m in MODELS])
    abl_vals = {"inferred": flowmo_pos, "zero": (0.44, 0.84), "shuffled": shuffled}
    abl = _write(root / "eval/ablation.csv", ["context", "h", "metric", "mean", "lo", "hi"],
                 [[c, h, "position", v[i], v[i] * 0.9, v[i] * 1.1] for c, v in abl_vals.items()
                  for i, h in enumerate((20, 60))])
    probe_rows = [["flowmo", f, t, r2, r2 - 0.05, r2 + 0.05, 100, 100] for f in ("z", "c", "z+c")
                  for t, r2 in (("momentum", 0.667), ("local_flow", 0.01), ("drift", -0.02))]
    probe_rows += [[m, "latent", "momentum", 0.5, 0.45, 0.55, 100, 100] for m in MODELS[1:]]
    probes = _write(root / "eval/probes.csv", ["model", "features", "target", "r2", "lo", "hi", "n_fit", "n_score"],
                    probe_rows)
    params = _write(root / "tables/params.csv", ["model", "label", "params", "paper_params", "rel_diff_pct"],
                    [["flowmo", "FlowMo-WM", 664220, 663964, 0.039], ["lewm", "LeWorldModel", 665040, 664612, 0.064],
                     ["rssm", "PlaNet/RSSM", 664728, 664644, 0.013], ["tdmpc2", "TD-MPC2", 667796, 667780, 0.002]])
    cells = []
    for m in METHODS:
        for b in ("twin", "triangle"):
            for t in TASKS:
                for f in FLOWS:
                    p = flowmo_success if m == "flowmo" else 0.7
                    if b == "twin" and f == "vortex":
                        p -= 0.4  # the twin is the flow-sensitive boat
                    lines = [[m, b, t, f, i, int(rng.random() < p), f"{rng.uniform(0, 2):.6f}",
                              f"{rng.uniform(50, 300):.6f}", int(rng.integers(50, 300))] for i in range(10)]
                    cells.append(_write(root / f"plan/{m}/{b}/{t}/{f}.csv",
                                        ["method", "boat", "task", "flow", "episode", "success", "final_distance",
                                         "energy", "steps"], lines))
    summarize(*cells, summary=root / "plan/summary.csv")
    return {"prediction_summary": summ, "ablation": abl, "probes": probes, "plan_summary": root / "plan/summary.csv",
            "params": params, "prediction": pred}


@pytest.fixture
def results(tmp_path):
    return synthetic_results(tmp_path / "results")


def test_planning_table_bolds_the_best_of_each_block(results, tmp_path):
    from flowmo.figures import planning_table

    out = {k: tmp_path / f"planning.{k}" for k in ("tex", "csv", "md")}
    planning_table.build(results["plan_summary"], **out)
    rows = list(csv.reader(open(out["csv"])))
    assert [r[0] for r in rows[1:]] == ["FlowMo-WM", "LeWorldModel", "PlaNet/RSSM", "TD-MPC2", "PID/LOS",
                                        "No-Flow LOS", "Current-Estimator LOS", "Oracle-Flow LOS"]
    md = out["md"].read_text().splitlines()[2:]
    tex = [line for line in out["tex"].read_text().splitlines() if line.endswith("\\\\") and "&" in line][2:]
    assert len(tex) == 8 and "\\midrule" in out["tex"].read_text()
    for block in (range(0, 4), range(4, 8)):
        for j, better in zip(range(1, 9), [max, min, min, min] * 2):
            vals = [float(rows[1 + i][j]) for i in block]
            best = better(vals)
            for i, v in zip(block, vals):
                cell_md = md[i].split(" | ")[j].strip(" |")
                cell_tex = tex[i].split(" & ")[j].rstrip(" \\")
                assert cell_md.startswith("**") == (v == best), (i, j, cell_md)
                assert cell_tex.startswith("\\textbf") == (v == best), (i, j, cell_tex)


def test_heatmap_values_equal_the_summary(results):
    from flowmo.figures.failure_by_flow import failure_matrix

    methods, families, mats = failure_matrix(results["plan_summary"])
    assert methods == list(METHODS) and families == list(FLOWS)
    rows = {(r["method"], r["boat"], r["flow"]): float(r["failure_pct"])
            for r in csv.DictReader(open(results["plan_summary"])) if r["task"] == "all"}
    for b, mat in mats.items():
        for i, m in enumerate(methods):
            for j, f in enumerate(families):
                assert mat[i, j] == rows[(m, b, f)]
    # the summary's failure % is 100 - success % of those cells' episodes
    cells = [r for r in csv.DictReader(open(results["plan_summary"].parent / "pid_los/twin/reach/vortex.csv"))]
    cells += [r for r in csv.DictReader(open(results["plan_summary"].parent / "pid_los/twin/square/vortex.csv"))]
    assert rows[("pid_los", "twin", "vortex")] == pytest.approx(100 * (1 - np.mean([int(r["success"]) for r in cells])))


def test_figures_rebuild_byte_identically(results, tmp_path):
    from flowmo.figures import architecture, experimental_setup, failure_by_flow, prediction_success

    cfg = profile("test")
    builds = {
        "pred": lambda o: prediction_success.build(results["prediction"], results["plan_summary"], o + ".pdf",
                                                   o + ".png"),
        "fail": lambda o: failure_by_flow.build(results["plan_summary"], o + ".pdf", o + ".png"),
        "setup": lambda o: experimental_setup.build(cfg, o + ".pdf", o + ".png"),
        "arch": lambda o: architecture.build(cfg, o + ".pdf", o + ".png"),
    }
    for name, build in builds.items():
        a, b = str(tmp_path / f"{name}-a"), str(tmp_path / f"{name}-b")
        build(a)
        build(b)
        for ext in (".pdf", ".png"):
            assert open(a + ext, "rb").read() == open(b + ext, "rb").read(), f"{name}{ext} differs on rebuild"
        assert open(a + ".pdf", "rb").read(4) == b"%PDF" and open(a + ".png", "rb").read(4) == b"\x89PNG"


def test_qualitative_rollouts_from_cell_trajectories(tmp_path):
    from flowmo.figures import qualitative_rollouts
    from flowmo.plan.cell import write_cell

    cfg = profile("test")
    cfg["plan"]["tasks"] = ["reach", "station_keeping"]
    flows = qualitative_rollouts.row_flows(cfg["plan"]["tasks"], cfg["plan"]["flows"])
    assert len(set(flows.values())) == 2, "a different family per row where the grid allows"
    traj = {}
    for b in ("twin", "triangle"):
        for t in cfg["plan"]["tasks"]:
            # a LOS execution stands in for FlowMo-WM's: the figure only reads the trajectories file
            write_cell(cfg, "oracle_los", b, t, flows[t], tmp_path / f"{b}{t}.csv", tmp_path / f"{b}{t}.npz",
                       log=lambda m: None)
            traj[f"{b}/{t}"] = tmp_path / f"{b}{t}.npz"
    for k in "ab":
        qualitative_rollouts.build(cfg, tmp_path / f"q{k}.pdf", tmp_path / f"q{k}.png", **traj)
    assert (tmp_path / "qa.png").read_bytes() == (tmp_path / "qb.png").read_bytes()


def test_small_tables(results, tmp_path):
    from flowmo.figures import ablation_table, params_table, probes_table

    ablation_table.build(results["ablation"], tmp_path / "a.tex", tmp_path / "a.csv", tmp_path / "a.md")
    rows = list(csv.reader(open(tmp_path / "a.csv")))
    assert [r[0] for r in rows[1:]] == ["Inferred context", "Zero context", "Shuffled context"]
    assert rows[3][1] == "0.560" and rows[3][3] == "1.100"
    probes_table.build(results["probes"], tmp_path / "p.tex", tmp_path / "p.csv", tmp_path / "p.md")
    rows = list(csv.reader(open(tmp_path / "p.csv")))
    assert rows[1][:2] == ["FlowMo-WM", "z"] and ["FlowMo-WM", "z+c", "0.667", "0.010", "-0.020"] in rows
    params_table.build(results["params"], tmp_path / "pa.tex", tmp_path / "pa.md")
    assert "664,220" in (tmp_path / "pa.md").read_text()


def test_the_ceiling_table_puts_the_planner_over_the_true_simulator_beside_each_learned_planner(results, tmp_path):
    """Per boat, all tasks then each task: the ceiling's success and each learned planner's, with Wilson intervals
    and counts from the two summaries; a learned planner without the ceiling's task is refused."""
    from flowmo.figures import ceiling_table
    from flowmo.figures.common import FigureError
    from flowmo.plan.cell import summarize
    from flowmo.stats import wilson

    cells = [_write(tmp_path / f"ceiling/{b}/{t}.csv", ["method", "boat", "task", "flow", "episode", "success",
                                                         "final_distance", "energy", "steps"],
                    [["ceiling", b, t, f, i, int(i < (4 if b == "twin" else 5)), 0.5, 100.0, 50] for f in FLOWS
                     for i in range(5)]) for b in ("twin", "triangle") for t in TASKS]
    summarize(*cells, summary=tmp_path / "ceiling_summary.csv")
    ceiling_table.build(tmp_path / "ceiling_summary.csv", results["plan_summary"], tmp_path / "c.tex",
                        tmp_path / "c.csv", tmp_path / "c.md")
    rows = list(csv.reader(open(tmp_path / "c.csv")))
    assert rows[0][2:] == ["Planner + true simulator", "FlowMo-WM", "LeWorldModel", "PlaNet/RSSM", "TD-MPC2"]
    assert [r[1] for r in rows[1:]] == ["All tasks", "Reach", "Square"] * 2
    lo, hi = wilson(24, 30)
    assert rows[1][2] == f"80.0 [{100 * lo:.1f}, {100 * hi:.1f}] (24/30)" and rows[4][2].startswith("100.0 [")
    summary = {(r["method"], r["boat"], r["task"]): r for r in csv.DictReader(open(results["plan_summary"]))
               if r["flow"] == "all"}
    got = summary[("lewm", "triangle", "square")]
    assert rows[6][3 + 1].endswith(f"({got['successes']}/{got['episodes']})")
    short = tmp_path / "short.csv"
    _write(short, list(summary[("lewm", "twin", "all")]), [list(r.values()) for k, r in summary.items()
                                                            if k != ("lewm", "triangle", "square")])
    with pytest.raises(FigureError, match="no triangle square rows of \\['lewm'\\]"):
        ceiling_table.build(tmp_path / "ceiling_summary.csv", short, tmp_path / "d.tex", tmp_path / "d.csv",
                            tmp_path / "d.md")


def test_figure_command_refuses_bad_inputs(tmp_path):
    from flowmo.cli import main

    (tmp_path / "s.csv").write_text("method,boat\nflowmo,twin\n")
    assert main(["fig-failure-by-flow", f"--in=summary={tmp_path}/s.csv", f"--out=pdf={tmp_path}/f.pdf",
                 f"--out=png={tmp_path}/f.png"]) == 2
    assert not (tmp_path / "f.pdf").exists()
    assert main(["fig-failure-by-flow", f"--in=summary={tmp_path}/missing.csv", f"--out=pdf={tmp_path}/f.pdf",
                 f"--out=png={tmp_path}/f.png"]) == 2
    assert main(["fig-failure-by-flow", "--in", "summary", f"--out=pdf={tmp_path}/f.pdf"]) == 2


def test_paper_build_says_clearly_that_it_needs_latexmk(tmp_path, capsys, monkeypatch):
    from flowmo.cli import main

    monkeypatch.setenv("PATH", str(tmp_path))  # a machine without TeX Live, wherever the test runs
    tex = REPO_ROOT / "paper/flowmo-wm.tex"
    assert main(["paper", "--in", f"tex={tex}", "--out", f"pdf={tmp_path / 'p.pdf'}"]) == 2
    assert "latexmk is not installed" in capsys.readouterr().err
    assert not (tmp_path / "p.pdf").exists()


def test_the_paper_rule_reads_the_files_its_source_includes(tmp_path):
    from flowmo.paper.build import paper_inputs
    from flowmo.stages import STAGES

    got = paper_inputs(REPO_ROOT / "paper/flowmo-wm.tex")
    assert got["tables"] == ["results/tables/planning.tex"]
    made = {f"figures/{s[4:]}.pdf" for s in STAGES if s.startswith("fig_")}
    assert len(got["figures"]) == 5 and set(got["figures"]) <= made, "each included figure is one the workflow makes"
    assert "figures/los_calibration.pdf" not in got["figures"], "the supplementary figure is not the paper's"
    (tmp_path / "p.tex").write_text("\\includegraphics[width=2cm]{figures/a}\\input{tables/b.tex}")
    assert paper_inputs(tmp_path / "p.tex") == {"tables": ["results/tables/b.tex"], "figures": ["figures/a.pdf"]}
