"""Build the paper's PDF with latexmk from ``paper/flowmo-wm.tex`` and the workflow's generated files.

The source refers to ``generated/numbers.tex``, ``tables/<name>.tex`` and ``figures/<name>.pdf``; the build
assembles exactly those (from the working directory's ``paper/generated``, ``results/tables`` and
``figures``) in a fresh ``paper/.build-*`` folder beside the source copy, runs latexmk there, moves the PDF
to its place, copies LaTeX's log to ``latex_log`` and removes the folder (kept, and named, when the build
fails).  The same inputs give the same PDF bytes: SOURCE_DATE_EPOCH fixes the PDF's dates and the source
sets no trailer ID.
"""

from __future__ import annotations

import os
import re
import shutil
import subprocess
import tempfile
from pathlib import Path

from flowmo.errors import FlowmoError
from flowmo.io import atomic_write_bytes


class PaperError(FlowmoError, RuntimeError):
    pass


def paper_inputs(tex) -> dict[str, list[str]]:
    """The generated files the source ``tex`` refers to, as workflow paths: ``tables``
    (``results/tables/<name>.tex``) and ``figures`` (``figures/<name>.pdf``): the paper rule's inputs."""
    text = Path(tex).read_text()
    tables = re.findall(r"\\input\{tables/([^}]+?)(?:\.tex)?\}", text)
    figures = re.findall(r"\\includegraphics(?:\[[^]]*\])?\{figures/([^}]+?)(?:\.pdf)?\}", text)
    return {"tables": [f"results/tables/{t}.tex" for t in sorted(set(tables))],
            "figures": [f"figures/{f}.pdf" for f in sorted(set(figures))]}


def have_latexmk() -> bool:
    return shutil.which("latexmk") is not None


#: The PDF's creation and modification dates (SOURCE_DATE_EPOCH): fixed, so a rebuild gives the same bytes.
SOURCE_DATE_EPOCH = "0"


def build_paper(tex, pdf, root=".", latex_log=None) -> None:
    """The paper's ``pdf`` from its source ``tex`` and the generated files under ``root``."""
    if not have_latexmk():
        raise PaperError("latexmk is not installed, so the paper PDF cannot be built; everything it needs "
                         "(paper/generated/numbers.tex, results/tables/*.tex, figures/*.pdf) is in place "
                         "(bash install.sh --paper installs TeX Live)")
    root = Path(root)
    (root / "paper").mkdir(parents=True, exist_ok=True)
    build = Path(tempfile.mkdtemp(prefix=".build-", dir=root / "paper"))
    for sub, src in (("generated", root / "paper" / "generated"), ("tables", root / "results" / "tables"),
                     ("figures", root / "figures")):
        shutil.copytree(src, build / sub)
    for extra in Path(tex).parent.glob("*.bib"):
        shutil.copy(extra, build / extra.name)
    shutil.copy(tex, build / Path(tex).name)
    env = dict(os.environ, SOURCE_DATE_EPOCH=SOURCE_DATE_EPOCH, FORCE_SOURCE_DATE="1")
    proc = subprocess.run(["latexmk", "-pdf", "-interaction=nonstopmode", "-halt-on-error", Path(tex).name],
                          cwd=build, capture_output=True, text=True, env=env)
    print(proc.stdout[-4000:], proc.stderr[-2000:])
    built, log = build / (Path(tex).stem + ".pdf"), build / (Path(tex).stem + ".log")
    if latex_log is not None and log.exists():
        atomic_write_bytes(latex_log, log.read_bytes())
    if proc.returncode != 0 or not built.exists():
        raise PaperError(f"latexmk failed on {tex} (exit {proc.returncode}); its files are kept in {build}")
    atomic_write_bytes(pdf, built.read_bytes())
    shutil.rmtree(build)
