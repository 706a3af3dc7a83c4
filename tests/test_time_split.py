"""`flowmo time-split`: the workflow's own DAG counted per stage and rule, and the projection of a run's wall time on
more cores, on planted job times."""

from pathlib import Path

import pytest
from conftest import workflow_rules

from flowmo.config import REPO_ROOT
from flowmo.stages import TRAINING_ORDER
from flowmo.tools import time_split
from flowmo.tools.time_split import Job


def planted() -> tuple[list[Job], list[float]]:
    """Data (1 s), two trainings of priority 10 (10 s and 20 s), each model's evaluation on 2 threads (2 s), four
    learned cells per model (3 s each), eight LOS cells (1 s each) and a summary of everything (1 s)."""
    jobs, seconds = [Job("generate_dataset", "data", 1, 0, "d.tsv")], [1.0]

    def add(rule, stage, threads, s, needs, priority=0):
        jobs.append(Job(rule, stage, threads, priority, f"{rule}/{len(jobs)}.tsv", tuple(needs)))
        seconds.append(float(s))
        return len(jobs) - 1

    trained = {m: add("train", "train", 1, s, [0], priority=10) for m, s in (("a", 10), ("b", 20))}
    for m in "ab":
        add("evaluate", "evaluate", 2, 2, [0, trained[m]])
        for _ in range(4):
            add("plan_cell_learned", "plan", 1, 3, [trained[m]])
    for _ in range(8):
        add("plan_cell_los", "plan", 1, 1, [])
    add("summarize_plan", "plan", 1, 1, range(len(jobs)))
    return jobs, seconds


def test_the_projection_follows_the_critical_path_and_the_cores():
    jobs, s = planted()
    # one core: everything in a row (the 2-thread evaluations scaled down to the one core)
    assert time_split.project(jobs, s, 1) == pytest.approx(sum(s))
    # many cores: data, b's training, its evaluation or cells, then the summary
    assert time_split.project(jobs, s, 64) == pytest.approx(1 + 20 + 3 + 1)
    # two cores: no faster than the critical path, no slower than the work shared out after b's training
    two = time_split.project(jobs, s, 2)
    assert 1 + 20 + 3 + 1 <= two <= sum(s) / 2 + 20
    assert time_split.project(jobs, s, 4) <= two <= time_split.project(jobs, s, 1)


def test_the_projection_refuses_a_cycle():
    jobs = [Job("a", "x", 1, 0, "a.tsv", (1,)), Job("b", "x", 1, 0, "b.tsv", (0,))]
    with pytest.raises(time_split.TimeSplitError, match="cycle"):
        time_split.project(jobs, [1.0, 1.0], 2)


@pytest.fixture(scope="module")
def test_profile_dag(tmp_path_factory):
    workdir = tmp_path_factory.mktemp("dag")
    return workdir, time_split.workflow_jobs([REPO_ROOT / "config" / "config.yaml",
                                              REPO_ROOT / "config" / "test.yaml"], workdir)


def test_every_rule_of_the_test_profile_is_counted_once_under_its_own_files_stage(test_profile_dag):
    workdir, jobs = test_profile_dag
    by_file = {stage: rules for stage, rules in workflow_rules().items() if stage != "Snakefile"}
    stage_of = {rule: stage for stage, rules in by_file.items() for rule in rules}
    assert len(stage_of) == sum(len(r) for r in by_file.values()), "one rule name in two files"
    # each job under the stage of the file that defines its rule (the learned cells' rule: plan_cell_learned here)
    for job in jobs:
        if job.rule != "all":
            assert job.stage == stage_of.get(job.rule, "common"), job
    # every job's benchmark file is its own: none counted twice, none missing but the target's
    files = [j.benchmark for j in jobs if j.benchmark]
    assert len(files) == len(set(files)) == len(jobs) - 1
    assert [j.rule for j in jobs if not j.benchmark] == ["all"]
    # the rules that once were miscounted: the ceiling apart from the learned cells; evaluate_ood on 2 threads
    rules = {j.rule: j for j in jobs}
    assert rules["plan_cell_ceiling"].stage == rules["plan_cell_learned"].stage == "plan"
    assert {j.threads for j in jobs if j.rule in ("evaluate", "evaluate_ood", "ablation", "probes")} == {2}
    # the trainings first, the longest first (flowmo.stages.TRAINING_ORDER); every other job after them
    train = {Path(j.benchmark).stem: j.priority for j in jobs if j.rule == "train"}
    assert sorted(train, key=lambda m: -train[m]) == list(TRAINING_ORDER)
    assert min(train.values()) > max(j.priority for j in jobs if j.rule not in ("train", "generate_dataset"))
    # a job waits for the jobs whose outputs it reads: a learned cell for its model's training
    cell = next(j for j in jobs if j.rule == "plan_cell_learned")
    assert [jobs[k].rule for k in cell.needs] == ["train"]
    assert not any(j.needs for j in jobs if j.rule in ("generate_dataset", "plan_cell_los", "plan_cell_ceiling"))

    # planted benchmark files: each job's seconds its index + 1, so each rule's sum is known
    for i, job in enumerate(jobs):
        if job.benchmark:
            path = workdir / job.benchmark
            path.parent.mkdir(parents=True, exist_ok=True)
            path.write_text(f"s\th:m:s\tmax_rss\tcpu_time\n{i + 1}\t0:00:01\t{10 * i}\t{i / 2}\n")
    stray = workdir / "results" / "benchmarks" / "plan" / "gone.tsv"
    stray.write_text("s\n1\n")
    rows = time_split.split(jobs, time_split.measure(jobs, workdir))
    for (stage, rule), r in rows.items():
        mine = [i for i, j in enumerate(jobs) if j.benchmark and (j.rule == rule or (not rule and j.stage == stage))]
        assert r["jobs"] == r["measured"] == len(mine)
        assert r["s"] == pytest.approx(sum(i + 1 for i in mine)) and r["cpu"] == pytest.approx(sum(mine) / 2)
    assert sum(r["jobs"] for (_, rule), r in rows.items() if rule) == len(files)
    assert time_split.strays(jobs, workdir) == [Path("results/benchmarks/plan/gone.tsv")]
    text = time_split.report(jobs, time_split.measure(jobs, workdir), time_split.strays(jobs, workdir), [2])
    assert "1 benchmark file(s) of no job of this DAG" in text and "projected wall time on 2 cores" in text


def test_a_malformed_benchmark_file_is_refused_naming_it(tmp_path):
    path = tmp_path / "b.tsv"
    path.write_text("seconds\n1\n")
    with pytest.raises(time_split.TimeSplitError, match=f"{path}: not a Snakemake benchmark file"):
        time_split.read_benchmark(path)


def test_a_run_without_a_manifest_needs_its_profile_named(tmp_path):
    with pytest.raises(time_split.TimeSplitError, match="give the profile with --configfile"):
        time_split.run_profile(tmp_path)


def test_the_trainings_order_is_the_references_measured_training_times_longest_first():
    """TRAINING_ORDER, the trainings' priorities, is the reference run's: its longest training first."""
    from flowmo.estimate import read_jobs

    jobs = read_jobs(REPO_ROOT / "reference" / "default" / "jobs.csv")
    times = {Path(b).stem: s for b, s in jobs.items() if b.startswith("results/benchmarks/train/")}
    assert sorted(times, key=lambda m: -times[m]) == list(TRAINING_ORDER)
