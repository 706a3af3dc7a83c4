"""`flowmo estimate`: a run's wall time projected from a reference run's job times, each scaled by its kind's
unit timed here against the reference's machine; on planted jobs, and the shipped reference's tables. End to end
on the test profile's run: tests/test_reference.py."""

import json
from pathlib import Path

import pytest

from flowmo.config import REPO_ROOT
from flowmo.estimate import (
    EstimateError,
    estimate,
    parse_wall,
    read_jobs,
    read_runs,
    read_units,
    record_run,
    reference_wall,
    scale_for,
    unit_names,
)
from flowmo.names import MODELS
from flowmo.tools.time_split import Job, project

ONE = {u: 1.0 for u in unit_names()}


def test_each_job_is_scaled_by_its_kinds_unit():
    ratios = {**ONE, "train_step:flowmo": 2.0, "train_step:lewm": 8.0, "decision:rssm": 3.0, "los_cell": 0.5}
    assert scale_for("train", "results/benchmarks/train/flowmo.tsv", ratios) == ("train_step:flowmo", 2.0)
    assert scale_for("train", "results/seeds/1/benchmarks/train/lewm.tsv", ratios) == ("train_step:lewm", 8.0)
    assert scale_for("plan_cells_learned", "results/benchmarks/plan/rssm/twin/square.tsv", ratios) == \
        ("decision:rssm", 3.0)
    # another torch stage: the training steps' geometric mean (2 * 8 * 1 * 1) ** (1 / 4) = 2
    assert scale_for("evaluate", "results/benchmarks/evaluate/tdmpc2.tsv", ratios) == \
        ("train_step (geometric mean)", pytest.approx(2.0))
    # numpy's work: the LOS cells, the ceiling, a figure
    for rule, bench in (("plan_cell_los", "results/benchmarks/plan/pid_los/twin/reach/none.tsv"),
                        ("plan_cell_ceiling", "results/benchmarks/plan/ceiling/twin/reach/none.tsv"),
                        ("figure", "results/benchmarks/figures/heatmap.tsv")):
        assert scale_for(rule, bench, ratios) == ("los_cell", 0.5)


def planted_jobs():
    """Data, FlowMo-WM's training, its learned cells and a LOS cell, then a summary."""
    return [Job("generate_dataset", "data", 1, 0, "b/data.tsv"),
            Job("train", "train", 1, 10, "b/train/flowmo.tsv", (0,)),
            Job("plan_cells_learned", "plan", 1, 0, "b/plan/flowmo/twin/square.tsv", (1,)),
            Job("plan_cell_los", "plan", 1, 0, "b/plan/pid_los/twin/reach/none.tsv"),
            Job("summarize_plan", "plan", 1, 0, "b/plan/summary.tsv", (2, 3)),
            Job("all", "Snakefile", 1, 0, None, (4,))]


def test_the_projection_schedules_the_reference_jobs_each_scaled_by_its_units_ratio():
    jobs = planted_jobs()
    times = {"b/data.tsv": 2.0, "b/train/flowmo.tsv": 100.0, "b/plan/flowmo/twin/square.tsv": 30.0,
             "b/plan/pid_los/twin/reach/none.tsv": 4.0, "b/plan/summary.tsv": 1.0}
    same = estimate(jobs, times, ONE, ONE, 2, ref_wall=None)
    assert same["wall_s"] == same["reference_schedule_s"] == 2 + 100 + 30 + 1
    assert not same["unmeasured"] and same["reference_wall_s"] is None
    # twice as slow a training step and decision here, the LOS cell unchanged: the critical path doubles but the
    # data (a torch stage: the training steps' geometric mean, 2 ** (1 / 4)) and the summary (the LOS cell's ratio)
    here = {**ONE, "train_step:flowmo": 2.0, "decision:flowmo": 2.0}
    slow = estimate(jobs, times, ONE, here, 2, ref_wall=140.0)
    assert slow["wall_s"] == pytest.approx(2 * 2 ** 0.25 + 200 + 60 + 1)
    assert slow["reference_schedule_s"] == 133 and slow["reference_wall_s"] == 140
    assert slow["per_stage"]["train"] == [100.0, 200.0]
    assert slow["per_stage"]["plan"] == [35.0, 65.0]
    # train.from: the trainings install a file, taken as 0 s
    installed = estimate(jobs, times, ONE, ONE, 2, ref_wall=None, installs=True)
    assert installed["wall_s"] == 2 + 30 + 1 and installed["per_stage"]["train"] == [0.0, 0.0]
    # a job the reference did not time: its rule's mean there, and named
    more = [*jobs[:-1], Job("plan_cell_los", "plan", 1, 0, "b/plan/pid_los/twin/reach/uniform.tsv")]
    got = estimate(more, times, ONE, ONE, 1, ref_wall=None)
    assert got["unmeasured"] == ["b/plan/pid_los/twin/reach/uniform.tsv"]
    assert got["wall_s"] == pytest.approx(project(more, [2, 100, 30, 4, 1, 4], 1))


def test_wall_times_read_as_clock_or_seconds_and_bad_ones_are_refused():
    assert parse_wall("70:12") == 70 * 60 + 12
    assert parse_wall("1:10:12") == 70 * 60 + 12
    assert parse_wall("4212") == 4212
    for bad in ("ten minutes", "1:2:3:4", "-5"):
        with pytest.raises(EstimateError, match="not H:MM:SS"):
            parse_wall(bad)


def manifest(commit="c" * 40, mhz=2450):
    return {"repository": {"commit": commit}, "profile": {"name": "default", "files": ["config/config.yaml"]},
            "machine": {"cpu": "AMD EPYC", "cpu_mhz": mhz, "cores": 2, "torch_cpu_capability": "AVX2"}}


def test_runs_csv_keeps_one_row_per_run_and_finds_the_references(tmp_path):
    path = tmp_path / "runs.csv"
    record_run(path, manifest(), 4000, "2026-12-24")
    record_run(path, manifest(mhz=2600), 2400, "2026-12-23", "a faster kind")
    rows = record_run(path, manifest(), 4212, "2026-12-24")  # the same run again: replaced
    assert [(r["date"], r["cpu_mhz"], r["wall_s"]) for r in rows] == [("2026-12-23", "2600", "2400"),
                                                                      ("2026-12-24", "2450", "4212")]
    assert read_runs(path) == rows and rows[0]["note"] == "a faster kind" and rows[1]["commit"] == "c" * 12
    assert rows[0]["files"] == "config/config.yaml"
    assert reference_wall(rows, manifest()) == 4212
    assert reference_wall(rows, manifest(commit="d" * 40)) is None
    # Snakemake lists the workflow's own config/config.yaml again where the command names it: one row names it once
    twice = manifest()
    twice["profile"]["files"] = ["config/config.yaml", "config/config.yaml", "config/from-reference.yaml"]
    rows = record_run(path, twice, 2119, "2026-12-25")
    assert rows[-1]["files"] == "config/config.yaml + config/from-reference.yaml"
    assert reference_wall(rows, twice) == 2119


def test_a_reference_without_its_tables_or_with_a_bad_one_is_refused_naming_it(tmp_path):
    with pytest.raises(EstimateError, match="units.csv: missing"):
        read_units(tmp_path / "units.csv")
    (tmp_path / "units.csv").write_text("unit,s,what\ntrain_step:flowmo,0.5,x\n")
    with pytest.raises(EstimateError, match="no positive time for the unit"):
        read_units(tmp_path / "units.csv")
    (tmp_path / "jobs.csv").write_text("benchmark,rule,stage,threads,s\n")
    with pytest.raises(EstimateError, match="lacks the column"):
        read_jobs(tmp_path / "jobs.csv")


def test_the_shipped_reference_has_the_estimates_tables_for_every_unit_and_job():
    ref = REPO_ROOT / "reference" / "default"
    units = read_units(ref / "units.csv")
    assert set(units) == set(unit_names())
    jobs = read_jobs(ref / "jobs.csv")
    assert {Path(b).stem for b in jobs if "/train/" in b} == set(MODELS)
    m = json.loads((ref / "manifest.json").read_text())
    assert reference_wall(read_runs(REPO_ROOT / "reference" / "runs.csv"), m), \
        "reference/runs.csv has no row of the reference run's wall time"
