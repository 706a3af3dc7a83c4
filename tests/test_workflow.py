"""End-to-end runs of the workflow on the test profile."""

import csv
import re
import shutil
from pathlib import Path

import pytest
from conftest import REPO_MARK, TEST_PROFILE, profile, snakemake

from flowmo.claims.catalogue import claims as claims_catalogue
from flowmo.claims.verdicts import VERDICTS
from flowmo.config import REPO_ROOT
from flowmo.data import generate_dataset, load_dataset
from flowmo.figures import FIGURES, TABLES
from flowmo.models import MODELS
from flowmo.names import LOS_METHODS


def test_all_runs_on_the_test_profile(workdir):
    out = (workdir / "run.out").read_text()
    for title in ("Claims", "Table 1 entries and bold marks"):
        assert f"{title} (profile: test; 1 training seed): " in out, "a successful run prints the claims' summary lines"
    if not shutil.which("latexmk"):
        assert "latexmk is not installed: `all` skips the paper PDF" in out
    else:  # with TeX Live, `all` builds the paper too (tests/test_paper.py reads it)
        assert (workdir / "paper" / "flowmo-wm.pdf").read_bytes()[:4] == b"%PDF"
    for split in ("train", "test"):
        ds = load_dataset(workdir / "results" / "data" / split, expect={"split": split})
        assert ds.n_episodes == profile("test")["data"][f"{split}_episodes"]
        log = (workdir / "results" / "logs" / "generate_dataset" / f"{split}.log").read_text().splitlines()
        assert log[0].startswith("config: .snakemake/flowmo/config-"), "the log names the run config it read"
        assert log[1].startswith(split)
        assert (workdir / "results" / "benchmarks" / "generate_dataset" / f"{split}.tsv").exists()


def test_workflow_output_equals_the_command_run_by_hand(workdir, tmp_path):
    cfg = profile("test")
    by_hand = generate_dataset(cfg, "test", tmp_path / "test", log=lambda m: None)
    wf = workdir / "results" / "data" / "test"
    def files(d):  # snakemake marks directory outputs with a hidden .snakemake_timestamp
        return {f.name: f.read_bytes() for f in d.iterdir() if not f.name.startswith(".")}

    assert files(by_hand) == files(wf)


def planned(workdir, profile) -> dict:
    """{job kind: count} of the jobs a dry run would execute: a rule's name, or for the figure and table rules
    the stage of the job's figure or table (``fig_<figure>``, ``tab_<table>``)."""
    out = snakemake(workdir, "-n", "all", "--configfile", str(profile)).stdout
    if "Nothing to be done" in out:
        return {}
    got: dict = {}
    for block in out.split("\nrule ")[1:]:
        rule = block.split(":", 1)[0]
        wildcards = re.search(r"^ +wildcards: (.*)$", block, re.M)
        given = dict(w.split("=", 1) for w in wildcards.group(1).split(", ")) if wildcards else {}
        kind = f"fig_{given['figure']}" if rule == "figure" else f"tab_{given['table']}" if "table" in given \
            and rule.startswith("table") else rule
        got[kind] = got.get(kind, 0) + 1
    return got


def test_second_run_does_nothing_and_changes_rerun_only_what_depends_on_them(workdir, tmp_path):
    assert planned(workdir, TEST_PROFILE) == {}
    base = TEST_PROFILE.read_text()
    cfg = profile("test")
    cells_per_method = 2 * len(cfg["plan"]["tasks"]) * len(cfg["plan"]["flows"])
    render = tmp_path / "render.yaml"
    render.write_text(base.replace("size: 24", "size: 32"))
    # what reads the evaluation, and what reads the planning summary (tables, figures, numbers, claims, and
    # with TeX Live the paper)
    reports = {"paper_numbers", "claims", "summary"} | ({"paper"} if shutil.which("latexmk") else set())
    # every model's evaluation outside the training distribution reads its checkpoint and the eval settings
    ood = {"evaluate_ood", "summarize_ood", "fig_ood_strength"}
    evaluation = {"gather_prediction", "ablation", "probes", "tab_ablation", "tab_probes", "fig_prediction_success"} \
        | reports | ood
    planning = {"summarize_plan", "los_calibration", "fig_los_calibration", "tab_planning", "fig_failure_by_flow",
                "fig_prediction_success", "failure_by_strength", "fig_failure_by_strength", "tab_ceiling",
                "summarize_ladder", "tab_ladder", "fig_ladder"} | reports
    got = planned(workdir, render)
    assert set(got) == {"all", "plan_cell_learned", "ladder_response", "fig_qualitative_rollouts", "train",
                        "evaluate"} | evaluation | planning, \
        "images change: models retrain, learned cells replan, LOS cells stay"
    assert got["train"] == got["evaluate"] == len(MODELS), "every model"
    assert got["evaluate_ood"] == len(cfg["ood"]["splits"]), "each split outside the training distribution, once"
    assert got["plan_cell_learned"] == len(MODELS) * cells_per_method
    arch = tmp_path / "arch.yaml"
    arch.write_text(base + "\nmodels:\n  lewm:\n    latent: 96\n")
    got = planned(workdir, arch)
    assert set(got) == {"all", "train", "count_params", "evaluate", "gather_prediction", "probes",
                        "plan_cell_learned", "ladder_response", "tab_params", "tab_probes",
                        "fig_prediction_success"} | ood | planning, \
        "one model's architecture: that model and what reads it (not FlowMo-WM's ablation or architecture figure)"
    assert got["train"] == got["evaluate"] == 1, "that model's training and evaluation only"
    assert got["plan_cell_learned"] == cells_per_method, "only that model's cells"
    style = tmp_path / "eval.yaml"
    style.write_text(base.replace("bootstrap: 50", "bootstrap: 60"))
    got = planned(workdir, style)
    # the ladder's summary draws its bootstrap intervals with the same count
    assert set(got) == {"all", "evaluate", "summarize_ladder", "tab_ladder", "fig_ladder"} | evaluation
    assert got["evaluate"] == len(MODELS)
    split = tmp_path / "ood.yaml"
    split.write_text(base.replace("stronger: {episodes: 6,", "stronger: {episodes: 8,"))
    got = planned(workdir, split)
    # (the numbers rerun too, as in every case here: their command names the config files, and this one is new)
    assert set(got) == {"all", "generate_ood_dataset"} | ood | reports, "one split outside the training distribution"
    assert got["generate_ood_dataset"] == got["evaluate_ood"] == 1, "that split only"
    planner = tmp_path / "planner.yaml"
    planner.write_text(base.replace("candidates: 8", "candidates: 12"))
    got = planned(workdir, planner)
    assert set(got) == {"all", "plan_cell_learned", "plan_cell_ceiling", "summarize_ceiling", "plan_ladder_rung",
                        "ladder_response", "fig_qualitative_rollouts"} | planning, \
        "a planner setting reruns the learned cells, the planner's ceiling and ladder and what reads them only"
    assert got["plan_cell_learned"] == len(MODELS) * cells_per_method and got["plan_cell_ceiling"] == cells_per_method
    one = tmp_path / "one_method.yaml"
    one.write_text(base.replace("plan:", "plan:\n  overrides:\n    rssm: {candidates: 12}", 1))
    got = planned(workdir, one)
    assert set(got) == {"all", "plan_cell_learned", "ladder_response"} | planning, \
        "one method's planning setting: its cells only"
    assert got["plan_cell_learned"] == cells_per_method and got["ladder_response"] == 2, "and its response per boat"
    episodes = tmp_path / "episodes.yaml"
    episodes.write_text(base.replace("\n  episodes: 1\n", "\n  episodes: 2\n"))
    got = planned(workdir, episodes)
    assert set(got) == {"all", "plan_cell_learned", "plan_cell_los", "plan_cell_ceiling", "summarize_ceiling",
                        "plan_ladder_rung", "ladder_response", "fig_qualitative_rollouts"} | planning
    assert got["plan_cell_learned"] == len(MODELS) * cells_per_method
    assert got["plan_cell_los"] == len(LOS_METHODS) * cells_per_method and got["plan_cell_ceiling"] == cells_per_method
    wider = tmp_path / "wider.yaml"
    wider.write_text(base.replace("flows: [none, uniform]", "flows: [none, uniform, shear]"))
    got = planned(workdir, wider)
    assert got["plan_cell_learned"] == got["plan_cell_los"] == 8, "widening the grid adds its new cells, reruns none"
    grouped = tmp_path / "grouped.yaml"
    grouped.write_text(base.replace("group_flows: false", "group_flows: true"))
    got = planned(workdir, grouped)
    assert "plan_cell_learned" not in got and "plan_cell_los" not in got, "grouping touches the learned cells only"
    assert got["plan_cells_learned"] == len(MODELS) * 2 * len(cfg["plan"]["tasks"]), \
        "one job per learned method, boat and task, for all its families"
    seed = tmp_path / "seed.yaml"
    seed.write_text(base + "\nseed: 7\n")
    assert {"generate_dataset", "train", "plan_cell_los"} <= set(planned(workdir, seed))


def test_evaluation_outputs(workdir):
    ev = workdir / "results" / "eval"
    pred = ev.joinpath("prediction.csv").read_text().splitlines()
    assert pred[0] == "model,h,metric,mean,lo,hi"
    assert {r.split(",")[0] for r in pred[1:]} == set(MODELS)
    summary = ev.joinpath("prediction_summary.csv").read_text().splitlines()
    assert summary[0] == "model,pos@20,pos@60,heading@60" and len(summary) == 1 + len(MODELS)
    assert {r.split(",")[0] for r in ev.joinpath("ablation.csv").read_text().splitlines()[1:]} == {
        "inferred", "zero", "shuffled"}
    assert ev.joinpath("probes.csv").read_text().startswith("model,features,target,r2,lo,hi,n_fit,n_score")
    assert {p.name for p in ev.joinpath("errors").iterdir()} == {f"{m}.npz" for m in MODELS} | {"ablation.npz"}
    from flowmo.ood import read_summary

    splits = list(profile("test")["ood"]["splits"])
    assert {p.name for p in ev.joinpath("ood").iterdir()} == set(splits)
    for n in splits:
        assert {r.split(",")[0] for r in ev.joinpath("ood", n, "prediction.csv").read_text().splitlines()[1:]} \
            == {*MODELS, "flowmo:zero", "flowmo:shuffled"}, "every model, and FlowMo-WM's ablated contexts"
    rows = read_summary(ev / "ood_summary.csv")
    assert {r["split"] for r in rows} >= {"test", *splits}
    assert {r["label"] for r in rows} == {*MODELS, "flowmo:zero", "flowmo:shuffled", "margin", "context_benefit",
                                          "windows"}


def test_planning_grid_outputs(workdir):
    from flowmo.names import DIAGNOSTICS, METHODS
    from flowmo.plan.cell import load_trajectories

    cfg = profile("test")
    plan = workdir / "results" / "plan"
    starts = {}
    for m in METHODS + DIAGNOSTICS:  # the planner's ceiling on the same episodes (plan.ceiling.episodes: all)
        for boat in ("twin", "triangle"):
            for task in cfg["plan"]["tasks"]:
                for flow in cfg["plan"]["flows"]:
                    rows = (plan / m / boat / task / f"{flow}.csv").read_text().splitlines()
                    assert len(rows) == 1 + cfg["plan"]["episodes"]
                    tr = load_trajectories(plan / m / boat / task / f"{flow}.trajectories.npz")
                    starts.setdefault((boat, task, flow), []).append(tr["poses"][:, 0])
                    assert (workdir / "results" / "benchmarks" / "plan" / m / boat / task / f"{flow}.tsv").exists()
    for key, s in starts.items():
        assert all((x == s[0]).all() for x in s), f"{key}: every method meets the same episodes"
    log = (workdir / "results" / "logs" / "plan" / "flowmo" / "twin" / "reach" / "none.log").read_text()
    assert "replanning every" in log, "the learned cell ran the sampling planner"
    summary = plan.joinpath("summary.csv").read_text().splitlines()
    assert summary[0] == "method,boat,task,flow,episodes,successes,success_pct,failure_pct,final_distance,energy,steps"
    assert sum(r.split(",")[0] == "flowmo" and r.split(",")[2:4] == ["all", "all"] for r in summary) == 2
    ceiling = plan.joinpath("ceiling_summary.csv").read_text().splitlines()
    assert ceiling[0] == summary[0] and {r.split(",")[0] for r in ceiling[1:]} == {"ceiling"}
    assert {r.split(",")[0] for r in summary[1:]} == set(METHODS), "the paper's grid summary without the ceiling"


def test_tables_figures_numbers_and_claims(workdir):

    for name in FIGURES:
        assert (workdir / "figures" / f"{name}.pdf").read_bytes()[:4] == b"%PDF"
        assert (workdir / "figures" / f"{name}.png").read_bytes()[:4] == b"\x89PNG"
    for table in TABLES:
        assert (workdir / "results" / "tables" / f"{table}.tex").read_text().startswith("\\begin{tabular}")
    numbers = (workdir / "paper" / "generated" / "numbers.tex").read_text()
    assert "\\newcommand{\\PosTwentyFlowmo}" in numbers and "\\newcommand{\\PlanFlowmoSuccesses}" in numbers
    claims = (workdir / "results" / "claims.md").read_text()
    assert claims.startswith("# Claims (profile: test; 1 training seed): ") and "## Table 1, entry by entry" in claims
    rows = list(csv.DictReader(open(workdir / "results" / "claims.csv")))
    assert len(rows) == len(claims_catalogue()) and {r["verdict"] for r in rows} <= set(VERDICTS)
    assert next(r for r in rows if r["id"] == "params_matched")["verdict"] == "reproduced", "the paper's models"
    assert "\\newcommand{\\ProfileBanner}{\\noindent\\fbox" in numbers and "Built from the test profile" in numbers
    proc = snakemake(workdir, "--report", "results/report.html", "--configfile", str(TEST_PROFILE))
    html = (workdir / "results" / "report.html").read_text()
    assert all(f in html for f in ("failure_by_flow.png", "planning.csv", "params.md", "claims.md")), \
        proc.stderr[-2000:]
    assert FIGURES["failure_by_flow"].caption[:60] in html and TABLES["params"].caption in html, "each its caption"
    # rebuilding a figure from the same results gives the same bytes; its module is an input
    before = {n: (workdir / "figures" / f"{n}.pdf").read_bytes() for n in ("failure_by_flow", "architecture")}
    snakemake(workdir, "--force", "figures/failure_by_flow.pdf", "figures/architecture.pdf", "--configfile",
              str(TEST_PROFILE))
    assert before == {n: (workdir / "figures" / f"{n}.pdf").read_bytes() for n in before}
    # an edit of the figure's code (snakemake compares checksums, so a touch alone is not an edit), made in the
    # copy of the checkout that the workdir's run came from (never in the checkout itself)
    module = Path((workdir / REPO_MARK).read_text()) / "src" / "flowmo" / "figures" / "failure_by_flow.py"
    assert REPO_ROOT not in module.parents
    text = module.read_bytes()
    module.write_bytes(text + b"\n# edited\n")
    paper = {"paper": 1} if shutil.which("latexmk") else {}
    assert planned(workdir, TEST_PROFILE) == {"all": 1, "fig_failure_by_flow": 1, **paper}, \
        "editing one figure's module rebuilds that figure only (and the paper that shows it)"
    module.write_bytes(text)
    assert planned(workdir, TEST_PROFILE) == {}, "the same bytes again: nothing to do"


def test_the_results_page_is_made_from_the_runs_own_summaries(workdir):
    from flowmo.summary import page

    text = (workdir / "results" / "summary.md").read_text()
    assert text == page(workdir / "results")
    assert text.startswith("# Results of the test run\n\n- commit: `")
    assert "| the shared planner over the true simulator (the ceiling) |" in text, "the test profile plans the ceiling"


def test_models_and_parameter_table(workdir):
    from flowmo.checkpoints import load_model

    cfg = profile("test")
    for m in MODELS:
        model, meta = load_model(workdir / "results" / "models" / f"{m}.pt", expect_model=m, cfg=cfg)
        assert meta["step"] == cfg["train"]["steps"]
        metrics = (workdir / "results" / "models" / f"{m}.metrics.csv").read_text().splitlines()
        assert metrics[0] == "step,loss,rollout,current,delta,kl,wall_s,samples_per_s"
    rows = (workdir / "results" / "tables" / "params.csv").read_text().splitlines()
    assert rows[0] == "model,label,params,paper_params,rel_diff_pct" and len(rows) == 5
    assert all(abs(float(r.split(",")[-1])) < 1.0 for r in rows[1:])


@pytest.mark.pipeline
def test_bad_config_stops_the_workflow_before_any_job(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("sim:\n  boats:\n    twin:\n      masss: [1, 2]\n")
    proc = snakemake(tmp_path, "all", "--configfile", str(bad), check=False)
    assert proc.returncode != 0
    assert "unknown config key(s) sim.boats.twin.masss" in proc.stdout + proc.stderr
    assert not (tmp_path / "results").exists()


def _code_stages(touched: set[Path], repo: Path) -> set[str]:
    """The figure, table, numbers and claims jobs whose code (flowmo.stages.module_files, read in ``repo``) holds
    one of ``touched``, as ``planned`` names them."""
    import importlib

    from flowmo.figures import entries

    stages = importlib.import_module("flowmo.stages")
    out = set()
    for stage in [*entries(), "paper_numbers", "claims", "manifest"]:
        files = {repo / "src" / p.relative_to(stages.PACKAGE.parent)
                 for p in stages.module_files(stages.STAGES[stage].function.split(":")[0])}
        if files & touched:
            out.add("claims" if stage == "manifest" else stage)
    return out


def test_editing_a_shared_module_reruns_exactly_the_outputs_whose_code_imports_it(workdir):
    """A table's or figure's rule depends on every project module its code imports (found from the code), so an
    edit of figures/common.py and stats.py (in the run's own checkout copy; Snakemake compares checksums, so a touch
    alone is not an edit) reruns the tables, figures and claims that import them, and nothing else."""
    repo = Path((workdir / REPO_MARK).read_text())
    touched = {repo / "src" / "flowmo" / "figures" / "common.py", repo / "src" / "flowmo" / "stats.py"}
    assert REPO_ROOT not in next(iter(touched)).parents
    saved = {p: p.read_bytes() for p in touched}
    try:
        for p, text in saved.items():
            p.write_bytes(text + b"\n# edited\n")
        got = set(planned(workdir, TEST_PROFILE))
    finally:
        for p, text in saved.items():
            p.write_bytes(text)
    direct = _code_stages(touched, repo)
    assert {"fig_failure_by_flow", "tab_ceiling", "claims"} <= direct, "these import common.py or stats.py"
    downstream = {"paper_numbers", "summary"} | ({"paper"} if shutil.which("latexmk") else set())  # read the claims
    assert got == {"all"} | direct | downstream
    assert planned(workdir, TEST_PROFILE) == {}, "the same bytes again: nothing to do"


def test_a_finished_run_moved_with_its_checkout_reruns_nothing(workdir, tmp_path):
    """Inputs and params name files relative to the run's folder: the run and its checkout copied elsewhere, in
    the same layout, dry-run to nothing."""
    repo = Path((workdir / REPO_MARK).read_text())
    moved = tmp_path / "moved"
    assert repo.parent == workdir.parent, "the shared run and its checkout lie side by side"
    new_repo, new_wd = moved / repo.name, moved / workdir.name
    shutil.copytree(repo, new_repo, symlinks=True)
    shutil.copytree(workdir, new_wd, symlinks=True)
    (new_wd / REPO_MARK).write_text(str(new_repo))
    assert planned(new_wd, TEST_PROFILE) == {}
