"""install.sh: it finds a Python >= 3.11 under its usual names, says clearly when there is none, and asks pip for
the torch build each option names."""

import os
import shutil
import subprocess
import sys

from flowmo.config import REPO_ROOT


def _which_python(tmp_path, python3):
    """install.sh --which-python with a PATH that offers only ``python3`` (and ``dirname``, which it uses)."""
    bin_dir = tmp_path / "bin"
    bin_dir.mkdir()
    (bin_dir / "python3").symlink_to(python3)
    (bin_dir / "dirname").symlink_to(shutil.which("dirname"))
    env = {k: v for k, v in os.environ.items() if k != "PYTHON"}
    env["PATH"] = str(bin_dir)
    return subprocess.run(["/bin/bash", str(REPO_ROOT / "install.sh"), "--which-python"], capture_output=True,
                          text=True, env=env)


def test_install_finds_a_python_called_python3(tmp_path):
    proc = _which_python(tmp_path, sys.executable)
    assert proc.returncode == 0, proc.stderr
    assert proc.stdout.strip() == str(tmp_path / "bin" / "python3")


def test_install_says_clearly_when_no_python_is_new_enough(tmp_path):
    old = tmp_path / "old_python"
    old.write_text("#!/bin/sh\n# a Python older than 3.11: fails the version check\nexit 1\n")
    old.chmod(0o755)
    proc = _which_python(tmp_path, old)
    assert proc.returncode != 0
    assert "no Python 3.11 or newer found (tried: python3.11 python3.12 python3.13 python3)" in proc.stderr


def _install_with_a_recording_pip(tmp_path, installed_torch, *options):
    """install.sh in a copy of its files, over a stand-in .venv whose Python records each pip call and answers
    the installed torch's version: what install.sh asks pip, in order, for ``options``."""
    for name in ("install.sh", "environment.lock", "pyproject.toml"):
        shutil.copy2(REPO_ROOT / name, tmp_path / name)
    venv_bin = tmp_path / ".venv" / "bin"
    venv_bin.mkdir(parents=True)
    calls = tmp_path / "pip-calls"
    (venv_bin / "python").write_text(
        "#!/bin/sh\n"
        f'if [ "$1" = "-m" ]; then shift 2; echo "$*" >> {calls}; exit 0; fi\n'
        f'case "$2" in *importlib.metadata*) echo {installed_torch} ;; *) echo "torch stand-in" ;; esac\n')
    (venv_bin / "python").chmod(0o755)
    proc = subprocess.run(["/bin/bash", str(tmp_path / "install.sh"), *options], capture_output=True, text=True,
                          env={**os.environ, "PYTHON": sys.executable})
    assert proc.returncode == 0, proc.stderr
    return [line.split() for line in calls.read_text().splitlines()]


def test_install_gpu_asks_for_the_public_cuda_build_of_the_pinned_version_after_the_lock(tmp_path):
    calls = _install_with_a_recording_pip(tmp_path, "2.13.0+cpu", "--gpu")
    pinned = next(line for line in (REPO_ROOT / "environment.lock").read_text().splitlines()
                  if line.startswith("torch=="))
    version = pinned.split("==")[1]
    assert [c[-1] for c in calls] == ["environment.lock", ".", f"torch==={version}"]


def test_install_cpu_puts_the_cpu_build_in_place_before_the_lock_and_only_where_it_is_missing(tmp_path):
    calls = _install_with_a_recording_pip(tmp_path, "2.13.0", "--cpu")
    assert "torch==2.13.0+cpu" in calls[0] and "--index-url" in calls[0]
    assert calls[1][-1] == "environment.lock"
    (tmp_path / "again").mkdir()
    again = _install_with_a_recording_pip(tmp_path / "again", "2.13.0+cpu", "--cpu")
    assert not any("torch==2.13.0+cpu" in c for c in again)
