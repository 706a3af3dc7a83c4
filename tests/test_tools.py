"""The `flowmo` command's tools for a person (flowmo.tools.TOOLS): listed by `flowmo --help`, each with its own
options; `flowmo calibrate-los` end to end at one episode per cell."""

import csv
import subprocess
import sys

from flowmo.cli import main as flowmo
from flowmo.config import REPO_ROOT
from flowmo.names import BOATS, LABELS, LOS_METHODS
from flowmo.paper.values import TABLE1
from flowmo.plan.calibration import CALIBRATION_COLUMNS
from flowmo.tools import TOOLS


def test_every_tool_is_a_verb_with_its_own_help():
    out = subprocess.run([sys.executable, "-m", "flowmo", "--help"], capture_output=True, text=True, check=True)
    for verb in TOOLS:
        assert verb in out.stdout
        got = subprocess.run([sys.executable, "-m", "flowmo", verb, "--help"], capture_output=True, text=True)
        assert got.returncode == 0 and got.stdout.startswith(f"usage: flowmo {verb}"), got.stderr


def test_calibrate_los_runs_every_controller_on_both_boats_beside_the_papers_entry(tmp_path, capsys):
    out = tmp_path / "los.csv"
    assert flowmo(["calibrate-los", "--episodes", "1", "--configfile", str(REPO_ROOT / "config" / "config.yaml"),
                   str(REPO_ROOT / "config" / "test.yaml"), "--out", str(out)]) == 0
    printed = capsys.readouterr().out
    for method in LOS_METHODS:
        for boat in BOATS:
            assert f"{TABLE1[(method, boat)][0]:6.1f}" in printed
        assert LABELS[method] in printed
    with open(out) as f:
        rows = list(csv.reader(f))
    assert tuple(rows[0]) == tuple(CALIBRATION_COLUMNS)
    assert {(r[0], r[1]) for r in rows[1:]} == {(b, m) for b in BOATS for m in LOS_METHODS}
