import os
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest

from flowmo.config import REPO_ROOT, default_config

TEST_PROFILE = REPO_ROOT / "config" / "test.yaml"
#: The test profile with its training cut to a few steps (tests/quick.yaml): for the runs that test the
#: workflow's machinery rather than what the models learn. As `--configfile` arguments.
QUICK_OVERLAY = Path(__file__).parent / "quick.yaml"
QUICK_PROFILE = (str(TEST_PROFILE), str(QUICK_OVERLAY))


#: A workdir whose run came from a copy of the checkout names that copy in this file.
REPO_MARK = ".flowmo-repo"


def _repo(workdir: Path) -> Path:
    mark = Path(workdir) / REPO_MARK
    return Path(mark.read_text()) if mark.exists() else REPO_ROOT


def snakemake_as_user(workdir: Path, *args) -> list:
    """Snakemake on the checkout copy's workflow in ``workdir``, as a user runs it (the workflow profile read)."""
    snakefile = _repo(workdir) / "workflow" / "Snakefile"
    return [sys.executable, "-m", "snakemake", "-s", str(snakefile), "-d", str(workdir), *args]


def snakemake_cmd(workdir: Path, *args) -> list:
    """A Snakemake run of the checkout copy's workflow in ``workdir``. Its rate limiter is Snakemake's default
    (100 jobs per 1 s) rather than the workflow profile's 1000 per 10 s: the tests' runs are short, and at a
    10 s timespan each would wait up to 10 s for its last timer before exiting."""
    return snakemake_as_user(workdir, "--cores", "2", "--max-jobs-per-timespan", "100/1s", *args)


def snakemake_env(workdir: Path) -> dict:
    """The environment of a run: the package imported from the copy the workdir's run came from."""
    return dict(os.environ, PYTHONPATH=str(_repo(workdir) / "src"))


def snakemake(workdir: Path, *args, check=True):
    proc = subprocess.run(snakemake_cmd(workdir, *args), capture_output=True, text=True, env=snakemake_env(workdir))
    if check and proc.returncode != 0:
        raise AssertionError(f"snakemake failed ({proc.returncode}):\n{proc.stdout}\n{proc.stderr}")
    return proc


def checkout_copy(dst: Path) -> Path:
    """A copy of the checkout's files (what git tracks, and what it does not ignore): tests that edit the code
    edit a copy, never the checkout."""
    listed = subprocess.run(["git", "ls-files", "-z", "--cached", "--others", "--exclude-standard"], cwd=REPO_ROOT,
                            capture_output=True, check=True).stdout.decode().split("\0")
    for rel in filter(None, listed):
        src = REPO_ROOT / rel
        if src.is_file():
            (dst / rel).parent.mkdir(parents=True, exist_ok=True)
            shutil.copy2(src, dst / rel)
    return dst


@pytest.fixture(scope="session")
def workdir(tmp_path_factory):
    """One uninterrupted `snakemake all` of the test profile, shared by the workflow tests, run from a copy of
    the checkout (so a test may edit the copy's code)."""
    repo = checkout_copy(tmp_path_factory.mktemp("checkout"))
    wd = tmp_path_factory.mktemp("workflow")
    (wd / REPO_MARK).write_text(str(repo))
    proc = snakemake(wd, "all", "--configfile", str(TEST_PROFILE))
    (wd / "run.out").write_text(proc.stdout)
    return wd


@pytest.fixture(scope="session")
def quick_workdir(tmp_path_factory):
    """One uninterrupted `snakemake all` of the quick profile (QUICK_PROFILE) from the checkout: the reference
    that the killed-and-resumed run and the SLURM run must equal byte for byte."""
    wd = tmp_path_factory.mktemp("quick")
    snakemake(wd, "all", "--configfile", *QUICK_PROFILE)
    return wd


@pytest.fixture
def cfg():
    return default_config()


@pytest.fixture
def rng():
    return np.random.default_rng(12345)
