"""The conda environment file of the workflow's rules, generated from environment.lock.

``flowmo conda-env`` writes ``workflow/envs/flowmo.yaml``: Python 3.11 from conda-forge and every pinned
runtime package of environment.lock through pip (the development tools, listed last in the lock after
``DEV_MARKER``, stay out), then the artifact itself, editable (its own requirements are already pinned
above). A test checks that the committed file is what this writes.
"""

from __future__ import annotations

from pathlib import Path

from flowmo.config import REPO_ROOT
from flowmo.io import atomic_write_text

#: The lock's line after which only development tools (tests, lint, formatting) follow.
DEV_MARKER = "# ---- development tools"


def conda_env_text(lock: Path) -> str:
    pins = []
    for line in Path(lock).read_text().splitlines():
        line = line.strip()
        if line.startswith(DEV_MARKER):
            break
        if line and not line.startswith("#"):
            pins.append(line)
    out = [
        "# Generated from environment.lock by `flowmo conda-env`; do not edit (a test checks it).",
        "# The conda environment of every rule: snakemake --sw-deployment-method conda ...",
        "name: flowmo-wm",
        "channels:",
        "  - conda-forge",
        "dependencies:",
        "  - python=3.11",
        "  - pip",
        "  - pip:",
    ]
    out += [f"      - {p}" for p in pins]
    out.append("      - -e ../..")
    return "\n".join(out) + "\n"


def write_conda_env(lock=REPO_ROOT / "environment.lock", env=REPO_ROOT / "workflow" / "envs" / "flowmo.yaml") -> None:
    """Write the rules' conda environment ``env`` from the ``lock``."""
    atomic_write_text(env, conda_env_text(Path(lock)))
