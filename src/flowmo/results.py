"""A run's results as pandas DataFrames, for a notebook: ``flowmo.results.load(path)``.

    from flowmo.results import load
    run = load("results")                 # a run's results/ folder, or a reference such as reference/default
    run.planning.pivot_table(index="method", columns="boat", values="success_pct")

``load`` reads a run's folder or a reference (``flowmo reference``, ``flowmo compare --save``: the same files
under the same paths) and returns a ``Results`` whose attributes are typed DataFrames, one per summary the
workflow writes (``TABLES``: the file, the stage that makes it, and each column's dtype). The files are read as
the workflow wrote them; nothing here writes.

Every profile runs every stage that writes these tables (a profile can change ``ood.splits`` but not empty it:
profiles merge over config/config.yaml), so no attribute is ever empty: a missing file (a run not finished, a
reference made before it kept every summary) is refused, naming the file and the rule that makes it
(``ResultsError``), and so is a file that does not read as its writer writes it.
"""

from __future__ import annotations

import json
from dataclasses import dataclass, field
from pathlib import Path

from flowmo.errors import FlowmoError

STRING, INT, FLOAT, BOOL = "string", "int64", "float64", "boolean"


@dataclass(frozen=True)
class Table:
    """One summary: its file below the run's folder, the rule that makes it, and its columns' dtypes."""

    path: str
    stage: str
    columns: dict
    doc: str = ""


#: attribute -> the table it reads. Column meanings: the writer's (``flowmo.evaluate``, ``flowmo.probes``,
#: ``flowmo.plan.cell``, ``flowmo.ood``, ``flowmo.plan.calibration``, ``flowmo.claims.report``).
#: The error columns of the prediction and ablation tables (``flowmo.evaluate.COLUMNS``).
_ERROR = {"h": INT, "metric": STRING, "mean": FLOAT, "lo": FLOAT, "hi": FLOAT}
#: The planning summary's columns (``flowmo.plan.cell.SUMMARY_COLUMNS``), the ceiling's too.
_SUMMARY = {"method": STRING, "boat": STRING, "task": STRING, "flow": STRING, "episodes": INT, "successes": INT,
            "success_pct": FLOAT, "failure_pct": FLOAT, "final_distance": FLOAT, "energy": FLOAT, "steps": FLOAT}
TABLES = {
    "prediction": Table("eval/prediction.csv", "gather_prediction", {"model": STRING, **_ERROR},
        "each model's mean position [m] and heading [rad] error at each horizon h, with its 95 % bootstrap "
        "interval over test episodes (lo, hi)"),
    "ablation": Table("eval/ablation.csv", "ablation", {"context": STRING, **_ERROR},
        "FlowMo-WM's error under each context (inferred, zero, shuffled) at each horizon, with its interval"),
    "probes": Table("eval/probes.csv", "probes", {
        "model": STRING, "features": STRING, "target": STRING, "r2": FLOAT, "lo": FLOAT, "hi": FLOAT,
        "n_fit": INT, "n_score": INT},
        "each linear probe's held-out R^2 with its 95 % interval, per model, feature set and target"),
    "planning": Table("plan/summary.csv", "summarize_plan", _SUMMARY,
        "each method's success per boat, task and flow family (task or flow 'all': pooled), and the mean final "
        "distance [m], energy and steps"),
    "episodes": Table("plan/episodes.csv", "summarize_plan", {
        "method": STRING, "boat": STRING, "task": STRING, "flow": STRING, "episode": INT, "success": BOOL,
        "final_distance": FLOAT, "energy": FLOAT, "steps": INT},
        "every planning episode of the grid: paired across methods by (boat, task, flow, episode)"),
    "ceiling": Table("plan/ceiling_summary.csv", "summarize_ceiling", _SUMMARY,
        "the shared planner over the true simulator on the grid's episodes, in the planning table's columns"),
    "ood": Table("eval/ood_summary.csv", "summarize_ood", {
        "split": STRING, "label": STRING, "statistic": STRING, "mean": FLOAT, "lo": FLOAT, "hi": FLOAT,
        "windows": INT, "episodes": INT},
        "the splits outside the training distribution against the test split: each statistic with its interval"),
    "los_calibration": Table("plan/los_calibration.csv", "los_calibration", {
        "boat": STRING, "method": STRING, "group": STRING, "value": STRING, "episodes": INT, "successes": INT,
        "success_pct": FLOAT, "lo_pct": FLOAT, "hi_pct": FLOAT, "final_distance": FLOAT, "energy": FLOAT,
        "steps": FLOAT, "paper_success_pct": FLOAT, "paper_final_distance": FLOAT, "paper_energy": FLOAT,
        "paper_steps": FLOAT},
        "the LOS controllers per boat and group (all, a task, a flow family, a strength bin) beside Table 1"),
    "claims": Table("claims.csv", "claims", {
        "id": STRING, "group": STRING, "verdict": STRING, "claim": STRING, "effect": FLOAT, "effect_lo": FLOAT,
        "effect_hi": FLOAT, "comparable": BOOL, "magnitude": STRING, "values": STRING, "note": STRING,
        "statistic": STRING, "source": STRING},
        "each claim's verdict, its effect with the 95 % interval (positive: the paper's direction), and its "
        "values against the paper's"),
}
MANIFEST = "manifest.json"


class ResultsError(FlowmoError, ValueError):
    """A run's folder that lacks a summary, or one that does not read as its writer writes it (named)."""


def table_of(rel: str) -> str:
    """The ``TABLES`` name of the summary at ``rel`` below a run's folder."""
    return next(name for name, t in TABLES.items() if t.path == rel)


def rows(root, name: str) -> tuple[Path, list[dict]]:
    """The path and the rows (dicts of text, by column) of the table ``name`` of the run at ``root``: the one
    reader of a run's summaries (``flowmo.compare``, ``load``). Refused, naming the file: missing, not text, a
    ragged row, a column its writer writes missing, no rows."""
    from flowmo.io import read_csv_rows

    table = TABLES[name]
    path = Path(root) / table.path
    if not path.is_file():
        raise ResultsError(f"{path}: missing (the {table.stage} rule makes it; a reference made by `flowmo "
                           f"reference` or `flowmo compare --save` holds it)")
    try:
        header, got = read_csv_rows(path, ResultsError)
    except UnicodeDecodeError as e:
        raise ResultsError(f"{path}: not a text CSV ({e})") from None
    lacking = [c for c in table.columns if c not in header]
    if lacking:
        raise ResultsError(f"{path}: lacks the column(s) {', '.join(lacking)} (header: {','.join(header)})")
    if not got:
        raise ResultsError(f"{path}: has no rows")
    return path, got


def number(path, i: int, row: dict, column: str, blank_ok=False) -> float:
    """Row ``i``'s ``column`` as a float (NaN where blank and ``blank_ok``), refused naming file, row and column."""
    import math

    text = row[column].strip()
    if text == "" and blank_ok:
        return math.nan
    try:
        return float(text)
    except ValueError:
        raise ResultsError(f"{path}: row {i}, column {column}: {row[column]!r} is not a number") from None


def read_manifest(root) -> dict:
    """The run manifest (``flowmo.manifest``) of the run at ``root``."""
    from flowmo.manifest import FORMAT

    path = Path(root) / MANIFEST
    if not path.is_file():
        raise ResultsError(f"{path}: missing (the claims rule writes it; a reference made by `flowmo reference` "
                           f"or `flowmo compare --save` holds it)")
    try:
        m = json.loads(path.read_text())
    except (ValueError, UnicodeDecodeError) as e:
        raise ResultsError(f"{path}: not JSON ({e})") from None
    if not isinstance(m, dict) or m.get("format") != FORMAT:
        raise ResultsError(f"{path}: not a run manifest (no \"format\": \"{FORMAT}\")")
    return m


#: The text a boolean column holds (planning episodes: 1/0; claims' comparable: yes/no).
TRUTH = {"1": True, "0": False, "yes": True, "no": False}


def _frame(root: Path, name: str):
    """The table ``name`` as a DataFrame of its documented dtypes, in ``TABLES``' column order."""
    import pandas as pd

    table = TABLES[name]
    path, got = rows(root, name)
    data = {}
    for c, dtype in table.columns.items():
        if dtype == STRING:
            data[c] = pd.array([r[c] for r in got], dtype="string")
        elif dtype == BOOL:
            bad = next((i for i, r in enumerate(got, 1) if r[c] not in TRUTH), None)
            if bad is not None:
                raise ResultsError(f"{path}: row {bad}, column {c}: {got[bad - 1][c]!r} is not 1/0 or yes/no")
            data[c] = pd.array([TRUTH[r[c]] for r in got], dtype="boolean")
        else:
            values = [number(path, i, r, c, blank_ok=dtype == FLOAT) for i, r in enumerate(got, 1)]
            if dtype == INT:
                bad = next((i for i, v in enumerate(values, 1) if not float(v).is_integer()), None)
                if bad is not None:
                    raise ResultsError(f"{path}: row {bad}, column {c}: {got[bad - 1][c]!r} is not a whole number")
            data[c] = pd.array([int(v) for v in values] if dtype == INT else values, dtype=dtype)
    return pd.DataFrame(data)


@dataclass
class Results:
    """A run's summaries (see ``TABLES`` for each attribute's file and columns) and its manifest (a dict)."""

    root: Path
    prediction: object = None
    ablation: object = None
    probes: object = None
    planning: object = None
    episodes: object = None
    ceiling: object = None
    ood: object = None
    los_calibration: object = None
    claims: object = None
    manifest: dict = field(default_factory=dict)


def load(path) -> Results:
    """The run (its ``results/`` folder) or reference at ``path``, every table of ``TABLES`` read with its dtypes."""
    root = Path(path)
    if not root.is_dir():
        raise ResultsError(f"{root}: no such folder (a run's results/, or a reference such as reference/default)")
    out = Results(root, manifest=read_manifest(root))
    for name in TABLES:
        setattr(out, name, _frame(root, name))
    return out
