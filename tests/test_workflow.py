"""End-to-end runs of the workflow on the test profile."""

import subprocess
import sys
from pathlib import Path

import pytest

from flowmo.config import REPO_ROOT, load
from flowmo.data import generate_dataset, load_dataset
from flowmo.models import MODELS

SNAKEFILE = REPO_ROOT / "workflow" / "Snakefile"
TEST_PROFILE = REPO_ROOT / "config" / "test.yaml"


def snakemake(workdir: Path, *args, check=True):
    cmd = [sys.executable, "-m", "snakemake", "-s", str(SNAKEFILE), "-d", str(workdir), "--cores", "2", *args]
    proc = subprocess.run(cmd, capture_output=True, text=True)
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


@pytest.fixture(scope="module")
def workdir(tmp_path_factory):
    wd = tmp_path_factory.mktemp("workflow")
    snakemake(wd, "all", "--configfile", str(TEST_PROFILE))
    return wd


def test_all_runs_on_the_test_profile(workdir):
    for split in ("train", "test"):
        ds = load_dataset(workdir / "results" / "data" / split, expect={"split": split})
        assert ds.n_episodes == load([REPO_ROOT / "config/config.yaml", TEST_PROFILE])["data"][f"{split}_episodes"]
        assert (workdir / "results" / "logs" / "generate_dataset" / f"{split}.log").read_text().startswith(split)
        assert (workdir / "results" / "benchmarks" / "generate_dataset" / f"{split}.tsv").exists()


def test_workflow_output_equals_the_command_run_by_hand(workdir, tmp_path):
    cfg = load([REPO_ROOT / "config/config.yaml", TEST_PROFILE])
    by_hand = generate_dataset(cfg, "test", tmp_path / "test", log=lambda m: None)
    wf = workdir / "results" / "data" / "test"
    def files(d):  # snakemake marks directory outputs with a hidden .snakemake_timestamp
        return {f.name: f.read_bytes() for f in d.iterdir() if not f.name.startswith(".")}

    assert files(by_hand) == files(wf)


def planned(workdir, profile):
    """Rule names of the jobs a dry run would execute (from its job-stats table)."""
    out = snakemake(workdir, "-n", "all", "--configfile", str(profile)).stdout
    if "Nothing to be done" in out:
        return set()
    table = out.split("Job stats:")[1].split("\n\n")[0].splitlines()[3:]
    return {line.split()[0] for line in table if line.strip() and not line.startswith("total")}


def test_second_run_does_nothing_and_changes_rerun_only_what_depends_on_them(workdir, tmp_path):
    assert planned(workdir, TEST_PROFILE) == set()
    base = TEST_PROFILE.read_text()
    render = tmp_path / "render.yaml"
    render.write_text(base.replace("size: 32", "size: 48"))
    evaluation = {"gather_prediction", "ablation", "probes"}
    every_model = {f"{verb}_{m}" for verb in ("train", "evaluate") for m in MODELS}
    assert planned(workdir, render) == {"all"} | every_model | evaluation, "images change: models retrain"
    arch = tmp_path / "arch.yaml"
    arch.write_text(base + "\nmodels:\n  lewm:\n    latent: 96\n")
    assert planned(workdir, arch) == {"all", "train_lewm", "count_params", "evaluate_lewm", "gather_prediction",
                                      "probes"}, "one model's architecture: that model and what reads it"
    style = tmp_path / "eval.yaml"
    style.write_text(base.replace("bootstrap: 50", "bootstrap: 60"))
    assert planned(workdir, style) == {"all"} | {f"evaluate_{m}" for m in MODELS} | evaluation
    seed = tmp_path / "seed.yaml"
    seed.write_text(base + "\nseed: 7\n")
    assert {"generate_dataset", "train_flowmo"} <= planned(workdir, seed)


def test_evaluation_outputs(workdir):
    ev = workdir / "results" / "eval"
    pred = ev.joinpath("prediction.csv").read_text().splitlines()
    assert pred[0] == "model,h,metric,mean,lo,hi"
    assert {r.split(",")[0] for r in pred[1:]} == set(MODELS)
    summary = ev.joinpath("prediction_summary.csv").read_text().splitlines()
    assert summary[0] == "model,pos@20,pos@60,heading@60" and len(summary) == 1 + len(MODELS)
    assert {r.split(",")[0] for r in ev.joinpath("ablation.csv").read_text().splitlines()[1:]} == {
        "inferred", "zero", "shuffled"}
    assert ev.joinpath("probes.csv").read_text().startswith("model,features,target,r2,n_fit,n_score")


def test_models_and_parameter_table(workdir):
    from flowmo.train import load_model

    cfg = load([REPO_ROOT / "config/config.yaml", TEST_PROFILE])
    for m in MODELS:
        model, meta = load_model(workdir / "results" / "models" / f"{m}.pt", expect_model=m, cfg=cfg)
        assert meta["step"] == cfg["train"]["steps"]
        metrics = (workdir / "results" / "models" / f"{m}.metrics.csv").read_text().splitlines()
        assert metrics[0] == "step,loss,rollout,current,delta,kl,wall_s,samples_per_s"
    rows = (workdir / "results" / "tables" / "params.csv").read_text().splitlines()
    assert rows[0] == "model,label,params,paper_params,rel_diff_pct" and len(rows) == 5
    assert all(abs(float(r.split(",")[-1])) < 1.0 for r in rows[1:])


def test_bad_config_stops_the_workflow_before_any_job(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("sim:\n  boats:\n    twin:\n      masss: [1, 2]\n")
    proc = snakemake(tmp_path, "all", "--configfile", str(bad), check=False)
    assert proc.returncode != 0
    assert "'masss' was unexpected" in proc.stdout + proc.stderr
    assert not (tmp_path / "results").exists()
