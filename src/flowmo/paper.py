"""Build the paper's PDF with latexmk from ``paper/flowmo-wm.tex`` and the workflow's generated files.

The source refers to ``generated/numbers.tex``, ``tables/<name>.tex`` and ``figures/<name>.pdf``; the build
assembles exactly those (from the working directory's ``paper/generated``, ``results/tables`` and
``figures``) in ``paper/build`` beside the source copy, runs latexmk there and moves the PDF to its place.
"""

from __future__ import annotations

import shutil
import subprocess
from pathlib import Path

from flowmo.errors import FlowmoError
from flowmo.io import atomic_write_bytes


class PaperError(FlowmoError, RuntimeError):
    pass


def have_latexmk() -> bool:
    return shutil.which("latexmk") is not None


def build_paper(tex, pdf, root=".") -> None:
    """The paper's ``pdf`` from its source ``tex`` and the generated files under ``root``."""
    if not have_latexmk():
        raise PaperError("latexmk is not installed, so the paper PDF cannot be built; everything it needs "
                         "(paper/generated/numbers.tex, results/tables/*.tex, figures/*.pdf) is in place")
    root = Path(root)
    build = root / "paper" / "build"
    if build.exists():
        shutil.rmtree(build)
    for sub, src in (("generated", root / "paper" / "generated"), ("tables", root / "results" / "tables"),
                     ("figures", root / "figures")):
        shutil.copytree(src, build / sub)
    for extra in Path(tex).parent.glob("*.bib"):
        shutil.copy(extra, build / extra.name)
    shutil.copy(tex, build / Path(tex).name)
    proc = subprocess.run(["latexmk", "-pdf", "-interaction=nonstopmode", "-halt-on-error", Path(tex).name],
                          cwd=build, capture_output=True, text=True)
    print(proc.stdout[-4000:], proc.stderr[-2000:])
    built = build / (Path(tex).stem + ".pdf")
    if proc.returncode != 0 or not built.exists():
        raise PaperError(f"latexmk failed on {tex} (exit {proc.returncode}); see {build}")
    atomic_write_bytes(pdf, built.read_bytes())
