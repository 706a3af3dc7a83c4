"""The conda environment file of the workflow's rules, generated from environment.lock.

``flowmo conda-env`` writes ``workflow/envs/flowmo.yaml``: Python 3.11 from conda-forge and every pinned
package of environment.lock through pip, then the artifact itself, editable (its own requirements are
already pinned above). A test checks that the committed file is what this writes.
"""

from __future__ import annotations

from pathlib import Path

from flowmo.io import atomic_write_text


def conda_env_text(lock: Path) -> str:
    pins = []
    for line in Path(lock).read_text().splitlines():
        line = line.strip()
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


def write_conda_env(lock, out) -> None:
    atomic_write_text(out, conda_env_text(Path(lock)))
