"""The paper's PDF, built by the workflow from the test profile's results with Debian's TeX Live and read back.

The suite installs TeX Live for it (``bash install.sh --paper``, conftest's SYSTEM_TOOLS) where root and apt
are present, before any test runs, so that every workflow run of the suite sees the same tools; elsewhere, or
with FLOWMO_TESTS_NO_INSTALL set, it skips, saying why.
"""

import re
import subprocess

import pytest
from conftest import TEST_PROFILE, require_tools, snakemake

from flowmo.config import REPO_ROOT

SOURCE = REPO_ROOT / "paper" / "flowmo-wm.tex"
PAGES = (9, 14)  # measured: 11 pages on the test profile's results
OVERFULL_PT = 10.0


@pytest.fixture(scope="session")
def tex_live():
    """Skip where TeX Live is missing after the session's installs, before the shared run (a session fixture, so
    set up first) is started for nothing."""
    require_tools("TeX Live")


@pytest.fixture(scope="module")
def paper(tex_live, workdir):
    """The test profile's run with its paper built (the workflow's own rule)."""
    snakemake(workdir, "paper/flowmo-wm.pdf", "--configfile", str(TEST_PROFILE))
    log = (workdir / "results" / "logs" / "paper" / "latex.log").read_text(errors="replace")
    text = subprocess.run(["pdftotext", "-layout", str(workdir / "paper" / "flowmo-wm.pdf"), "-"],
                          capture_output=True, text=True, check=True).stdout
    return workdir, log, text


def test_the_paper_builds_without_errors_undefined_references_or_wide_overfull_boxes(paper):
    workdir, log, _ = paper
    assert (workdir / "paper" / "flowmo-wm.pdf").read_bytes()[:4] == b"%PDF"
    errors = [line for line in log.splitlines() if line.startswith("!")]
    assert not errors, errors
    flat = log.replace("\n", "")  # TeX wraps its log at 79 characters
    assert "undefined" not in flat.lower(), re.findall(r".{80}undefined.{40}", flat, flags=re.I)[:5]
    wide = [float(w) for w in re.findall(r"Overfull \\hbox \((\d+(?:\.\d+)?)pt too wide", log)]
    assert all(w <= OVERFULL_PT for w in wide), f"overfull boxes wider than {OVERFULL_PT} pt: {wide}"
    info = subprocess.run(["pdfinfo", str(workdir / "paper" / "flowmo-wm.pdf")], capture_output=True, text=True,
                          check=True).stdout
    pages = int(re.search(r"^Pages:\s+(\d+)", info, flags=re.M).group(1))
    assert PAGES[0] <= pages <= PAGES[1], pages


def test_every_figure_is_embedded(paper):
    _, log, _ = paper
    flat = log.replace("\n", "")
    figures = re.findall(r"\\includegraphics(?:\[[^]]*\])?\{([^}]+)\}", SOURCE.read_text())
    assert figures
    for fig in figures:
        name = fig if fig.endswith(".pdf") else fig + ".pdf"
        assert f"<./{name}>" in flat, f"{name} is not embedded in the PDF"


def test_the_numbers_in_the_pdf_are_the_runs(paper):
    """Every generated macro the text uses appears, with its value from this run, in the PDF's text."""
    workdir, _, text = paper
    numbers = (workdir / "paper" / "generated" / "numbers.tex").read_text()
    values = dict(re.findall(r"\\newcommand\{\\([A-Za-z]+)\}\{(.*)\}$", numbers, flags=re.M))
    body = SOURCE.read_text().split("\\begin{document}", 1)[1]
    used = {m for m in re.findall(r"\\([A-Z][A-Za-z]+)", body) if m in values}
    assert len(used) >= 10, used
    # math mode prints a minus sign, and TeX an apostrophe as a right single quote
    text = text.replace("\u2212", "-").replace("\u2019", "'")
    flat = re.sub(r"\s+", "", text)
    joined = re.sub(r"\s+", "", re.sub(r"-\n", "", text))  # words TeX hyphenated, whole

    def printed(value):  # the macro's text as the PDF shows it
        return value.replace("{,}", ",").replace("\\%", "%").replace("$", "").replace(" ", "")

    plain = {m for m in used if "\\" not in printed(values[m])}  # numbers, words, the prose macros' sentences
    assert {"GainSentence", "HeadingTrend", "HighestSuccess", "TrainEpisodes", "TrainDevice"} <= plain
    missing = {m: values[m] for m in plain if printed(values[m]) not in flat and printed(values[m]) not in joined}
    assert not missing, f"macro values not found in the PDF's text: {missing}"
    # the banner tallies claims.csv, as claims.md's first line does, without the count of training seeds
    claims = (workdir / "results" / "claims.md").read_text().splitlines()[0].lstrip("# ")
    claims = claims.replace("; 1 training seed)", ")")
    assert "Builtfromthetestprofile" in joined and claims.replace(" ", "") in joined, "page 1's banner with its claims"


def test_the_paper_rebuilds_to_the_same_bytes_and_leaves_no_build_folder(paper, tmp_path):
    from flowmo.paper.build import build_paper

    workdir, _, _ = paper
    build_paper(SOURCE, tmp_path / "again.pdf", root=workdir, latex_log=tmp_path / "latex.log")
    assert (tmp_path / "again.pdf").read_bytes() == (workdir / "paper" / "flowmo-wm.pdf").read_bytes()
    assert not list((workdir / "paper").glob(".build-*")), "the build folder is removed after a build"
