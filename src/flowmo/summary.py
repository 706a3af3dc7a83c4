"""A run's results page (``results/summary.md``): the run's commit, profile and machine, its headline numbers
beside the paper's with the distance between them, and what it reproduces and what it does not, made from the
run's own summaries alone.

Its sources are the files a reference keeps (``flowmo.compare.REFERENCE_FILES``: the prediction table, the
planning summary, the claims and the manifest) and, where the run has it, the planner's ceiling's summary, so
the same page is made for a run's ``results/`` and for ``reference/default/``:

    .venv/bin/flowmo summary --in results=reference/default --out md=reference/default/summary.md
"""

from __future__ import annotations

from pathlib import Path

from flowmo.compare import CEILING, read_planning, read_run
from flowmo.io import atomic_write_text
from flowmo.manifest import header_lines
from flowmo.names import BOATS, LABELS, LOS_METHODS, PAPER_MODELS
from flowmo.paper import values as P

#: The prediction table's columns: (metric, horizon, the paper's value's key in ``P.PREDICTION``).
PREDICTION_COLUMNS = (("position", 1, None), ("position", 20, "pos@20"), ("position", 60, "pos@60"),
                      ("heading", 1, None), ("heading", 60, "heading@60"))
#: The paper's values for the other models (the closest comparison model it names at a horizon).
_CLOSEST = {key: (model, value) for key, (model, value) in P.CLOSEST.items() if model}


def _paper_prediction(model: str, key: str | None) -> float | None:
    if key is None:
        return None
    if model == "flowmo":
        return P.PREDICTION[key]
    closest = _CLOSEST.get(key)
    return closest[1] if closest and closest[0] == model else None


def _distance(ours: float, paper: float, unit: str, relative: bool) -> str:
    d = ours - paper
    text = f"{abs(d):.3f}{unit}" if unit != " points" else f"{abs(d):.1f} points"
    text += " above" if d > 0 else " below" if d < 0 else ""
    if relative and paper:
        text += f" ({100 * d / paper:+.0f} %)"
    return text if d else "equal"


def _prediction(run) -> tuple[list[str], list[str]]:
    head = ["model", *(f"{'pos' if metric == 'position' else 'heading'}@{h} [{'m' if metric == 'position' else 'rad'}]"
                       for metric, h, _ in PREDICTION_COLUMNS)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    said = []
    for model in [m for m in PAPER_MODELS if any(k[0] == m for k in run.prediction)]:
        cells = []
        for metric, h, key in PREDICTION_COLUMNS:
            ours = run.prediction.get((model, metric, h))
            paper = _paper_prediction(model, key)
            cell = ours.text() if ours else "-"
            if paper is not None:
                cell += f" (paper {paper:.3f})"
                if ours:
                    unit = " m" if metric == "position" else " rad"
                    said.append(f"{LABELS[model]}'s {'pos' if metric == 'position' else 'heading'}@{h} is "
                                f"{ours.value:.3f}{unit} [{ours.lo:.3f}, {ours.hi:.3f}]; the paper: {paper:.3f}{unit}; "
                                f"{_distance(ours.value, paper, unit, True)}.")
            cells.append(cell)
        lines.append(f"| {LABELS[model]} | " + " | ".join(cells) + " |")
    return lines, said


def _success(cell) -> str:
    return f"{cell['success'].text('{:.1f}')} ({cell['successes']}/{cell['episodes']})" if cell else "-"


def _planning(run, ceiling: dict) -> tuple[list[str], list[str]]:
    head = ["method", *(f"{b}: ours [95 % Wilson]" for b in BOATS), *(f"{b}: paper" for b in BOATS)]
    lines = ["| " + " | ".join(head) + " |", "|" + "---|" * len(head)]
    said = []
    for method in [*PAPER_MODELS, *LOS_METHODS]:
        cells = [run.planning.get((method, b, "all", "all")) for b in BOATS]
        if not any(cells):
            continue
        lines.append(f"| {LABELS[method]} | " + " | ".join(_success(c) for c in cells) + " | "
                     + " | ".join(f"{P.TABLE1[(method, b)][0]:.1f}" for b in BOATS) + " |")
        for b, c in zip(BOATS, cells):
            if c and method in PAPER_MODELS:
                paper = P.TABLE1[(method, b)][0]
                ours = c["success"]
                entry = run.claims.get(f"table1_{method}_{b}_success_pct")
                said.append(f"{LABELS[method]} plans {ours.value:.1f} % [{ours.lo:.1f}, {ours.hi:.1f}] of {b} "
                            f"episodes; the paper: "
                            f"{paper:.1f} %; {_distance(c['success'].value, paper, ' points', False)}"
                            + (f"; Table 1's entry: {entry['verdict']}"
                               + (" at this profile" if entry["verdict"] == "not comparable" else "")
                               if entry else "") + ".")
    cells = [ceiling.get(("ceiling", b, "all", "all")) for b in BOATS]
    for b, c in zip(BOATS, cells):
        if c:
            said.append(f"The shared planner over the true simulator (the ceiling) plans {c['success'].value:.1f} % "
                        f"[{c['success'].lo:.1f}, {c['success'].hi:.1f}] of the same {b} episodes.")
    if any(cells):
        lines.append("| the shared planner over the true simulator (the ceiling) | "
                     + " | ".join(_success(c) for c in cells) + " | " + " | ".join("-" for _ in BOATS) + " |")
    return lines, said


def claims_section(run) -> list[str]:
    """The claims check's two lines and the claims by verdict (Table 1's entries aside), as list items."""
    from flowmo.compare import claims_lines

    out = [f"- {line}" for line in claims_lines(run)]
    by = {}
    for cid, c in run.claims.items():
        if c["group"] != "Table 1":
            by.setdefault(c["verdict"], []).append(cid)
    for verdict in ("reproduced", "direction", "direction, magnitude not reproduced", "inconclusive", "contradicted",
                    "not comparable"):
        if by.get(verdict):
            out.append(f"- {verdict}: {', '.join(f'`{c}`' for c in by[verdict])}")
    return out


def _ceiling(root: Path) -> dict:
    return read_planning(root, CEILING) if (root / CEILING).is_file() else {}


def headline(results) -> list[str]:
    """The page's sentences of what the run reproduces and how far it is from the paper: each learned method's
    success per boat, the ceiling's, then the prediction errors the paper gives."""
    root = Path(results)
    run = read_run(root)
    return [*_planning(run, _ceiling(root))[1], *_prediction(run)[1]]


def page(results) -> str:
    """The results page of the run (or reference) whose summaries lie in ``results``."""
    root = Path(results)
    run = read_run(root)
    ceiling = _ceiling(root)
    pred, pred_said = _prediction(run)
    plan, plan_said = _planning(run, ceiling)
    lines = [f"# Results of the {run.manifest.get('profile', {}).get('name', 'unknown')} run", "",
             *header_lines(run.manifest), "",
             "Made by the workflow from this run's own summaries (`flowmo.summary`); every interval is 95 %: "
             "a bootstrap over test episodes for prediction, Wilson's for success rates.", "",
             "## What this run reproduces, and how far it is from the paper", "",
             *(f"- {s}" for s in [*plan_said, *pred_said]), "",
             "## The claims check (`claims.md`)", "", *claims_section(run), "",
             "## Prediction error, mean [95 % interval], beside the paper's", "", *pred, "",
             "## Planning success per boat, beside the paper's (Table 1)", "", *plan, ""]
    if not ceiling:
        lines += ["The planner's ceiling is not among these summaries (`plan/ceiling_summary.csv`).", ""]
    return "\n".join(lines)


def write_summary(md, results) -> str:
    """Write ``results``' page (``page``) to ``md``, atomically; return its one-line summary."""
    text = page(results)
    atomic_write_text(md, text)
    return f"{md}: the results page of {results} ({len(text.splitlines())} lines)"
