"""install.sh: it finds a Python >= 3.11 under its usual names, and says clearly when there is none."""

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
