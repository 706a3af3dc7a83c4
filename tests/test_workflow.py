"""End-to-end runs of the workflow on the test profile."""

import subprocess
import sys
from pathlib import Path

import pytest

from flowmo.config import REPO_ROOT, load
from flowmo.data import generate_dataset, load_dataset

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


def test_second_run_does_nothing_and_other_sections_do_not_rerun_data(workdir, tmp_path):
    out = snakemake(workdir, "-n", "all", "--configfile", str(TEST_PROFILE)).stdout
    assert "Nothing to be done" in out
    other = tmp_path / "other.yaml"
    other.write_text(TEST_PROFILE.read_text().replace("size: 32", "size: 48"))
    assert "Nothing to be done" in snakemake(workdir, "-n", "all", "--configfile", str(other)).stdout
    seed = tmp_path / "seed.yaml"
    seed.write_text(TEST_PROFILE.read_text() + "\nseed: 7\n")
    assert "generate_dataset" in snakemake(workdir, "-n", "all", "--configfile", str(seed)).stdout


def test_bad_config_stops_the_workflow_before_any_job(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("sim:\n  boats:\n    twin:\n      masss: [1, 2]\n")
    proc = snakemake(tmp_path, "all", "--configfile", str(bad), check=False)
    assert proc.returncode != 0
    assert "'masss' was unexpected" in proc.stdout + proc.stderr
    assert not (tmp_path / "results").exists()
