import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flowmo.config import REPO_ROOT, default_config

SNAKEFILE = REPO_ROOT / "workflow" / "Snakefile"
TEST_PROFILE = REPO_ROOT / "config" / "test.yaml"


def snakemake_cmd(workdir: Path, *args) -> list:
    return [sys.executable, "-m", "snakemake", "-s", str(SNAKEFILE), "-d", str(workdir), "--cores", "2", *args]


def snakemake(workdir: Path, *args, check=True):
    proc = subprocess.run(snakemake_cmd(workdir, *args), capture_output=True, text=True)
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


@pytest.fixture(scope="session")
def workdir(tmp_path_factory):
    """One uninterrupted `snakemake all` of the test profile, shared by the workflow tests."""
    wd = tmp_path_factory.mktemp("workflow")
    proc = snakemake(wd, "all", "--configfile", str(TEST_PROFILE))
    (wd / "run.out").write_text(proc.stdout)
    return wd


@pytest.fixture
def cfg():
    return default_config()


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
