"""One run's summaries beside another's (a reviewer's run beside a reference run), each value with both intervals.

A run's values are compared through four small files of its ``results/`` folder (``REFERENCE_FILES``); a
reference also keeps the run's other summaries and its models (``REFERENCE_EXTRA``, ``MODELS_DIR``;
``save_reference`` copies them into ``reference/<name>/``, mirroring ``results/``), held to their bytes on one
machine kind:

* ``eval/prediction.csv`` (``flowmo.evaluate.gather_prediction``): each model's position and heading error at
  every horizon, with its bootstrap interval over test episodes;
* ``plan/summary.csv`` (``flowmo.plan.cell.summarize``): each method's successes per boat, task and flow family,
  here with 95 % Wilson intervals, and its final distance, energy and steps (means, no interval);
* ``claims.csv`` (``flowmo.claims.report``): each claim's effect with its 95 % interval and its verdict;
* ``manifest.json`` (``flowmo.manifest``): what made the run: commit, profile, machine, versions.

Where both intervals of a value exist and do not overlap, its line is marked ``*``. Nothing here judges which run
is right: the marks say where the two runs' values differ by more than either's uncertainty.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from pathlib import Path

from flowmo import results as run_files

PREDICTION, PLANNING, CLAIMS, MANIFEST = "eval/prediction.csv", "plan/summary.csv", "claims.csv", "manifest.json"
#: The planner's ceiling's summary (``flowmo.plan.cell.summarize``): the planning summary's columns.
CEILING = "plan/ceiling_summary.csv"
#: The files every reference holds, as paths below a run's ``results/``: the four the comparison's values come from.
REFERENCE_FILES = (PREDICTION, PLANNING, CLAIMS, MANIFEST)
#: The run's other summaries, which a reference keeps where the run's profile made them (each stage's file: the
#: prediction summary, the ablation, the probes, the evaluation outside the training distribution, every planning
#: episode, the planner's ceiling, the LOS calibration, failure against flow strength, the planner's ladder, the
#: parameter table, and the two pages). On one machine kind the comparison holds each to the reference's bytes.
REFERENCE_EXTRA = ("eval/prediction_summary.csv", "eval/ablation.csv", "eval/probes.csv", "eval/ood_summary.csv",
                   "eval/ood_bins.csv", "plan/episodes.csv", CEILING, "plan/ceiling_episodes.csv",
                   "plan/los_calibration.csv", "plan/flow_strength.csv", "plan/failure_by_strength.csv",
                   "plan/ladder.csv", "tables/params.csv", "claims.md", "summary.md")
#: Where a reference keeps the run's model files (``results/models/<model>.pt``, training seed 0's) and their
#: training metrics (``<model>.metrics.csv``: the losses, and the step times, which differ between any two runs).
MODELS_DIR = "models"
METRICS_SUFFIX = ".metrics.csv"
#: The files that describe the run (its commit, machine and code), which differ between any two runs' folders and
#: so are not held to the reference's bytes.
DESCRIBED = (MANIFEST, "claims.md", "summary.md")
#: The columns each CSV must have (its writer's; ``tests/test_compare.py`` holds them to the writers').
COLUMNS = {
    PREDICTION: ("model", "h", "metric", "mean", "lo", "hi"),
    PLANNING: ("method", "boat", "task", "flow", "episodes", "successes", "final_distance", "energy", "steps"),
    CLAIMS: ("id", "group", "verdict", "claim", "effect", "effect_lo", "effect_hi", "comparable"),
}
#: The manifest's parts whose differences are printed first, in this order (then any other part).
MANIFEST_ORDER = ("repository", "profile", "machine", "software", "models")
MARK = "*"


#: A summary file that is missing or malformed (named in the message): ``flowmo.results``' error.
CompareError = run_files.ResultsError


@dataclass(frozen=True)
class Interval:
    """A value with its 95 % interval (``lo`` and ``hi`` NaN where it has none)."""

    value: float
    lo: float = math.nan
    hi: float = math.nan

    @property
    def has_interval(self) -> bool:
        return not (math.isnan(self.lo) or math.isnan(self.hi))

    def text(self, fmt: str = "{:.3f}") -> str:
        if math.isnan(self.value):
            return "-"
        out = fmt.format(self.value)
        return f"{out} [{fmt.format(self.lo)}, {fmt.format(self.hi)}]" if self.has_interval else out


def overlap(a: Interval | None, b: Interval | None) -> bool | None:
    """Whether the two intervals share a point; None where either value or interval is missing."""
    if a is None or b is None or not (a.has_interval and b.has_interval):
        return None
    return a.lo <= b.hi and b.lo <= a.hi


def marked(a: Interval | None, b: Interval | None) -> bool:
    """A value to mark: both intervals exist and do not overlap."""
    return overlap(a, b) is False


# ---- reading a run's summaries ----------------------------------------------------------------------------------

def _rows(root: Path, rel: str) -> list[dict]:
    """The rows of the summary at ``rel`` (``flowmo.results.rows``: the one reader of a run's files)."""
    return run_files.rows(root, run_files.table_of(rel))[1]


_number = run_files.number


def read_prediction(root) -> dict:
    """{(model, metric, h): Interval} from ``eval/prediction.csv``."""
    path, out = Path(root) / PREDICTION, {}
    for i, r in enumerate(_rows(root, PREDICTION), 1):
        h = _number(path, i, r, "h")
        if not h.is_integer():  # nan and inf too (int() of either raises)
            raise CompareError(f"{path}: row {i}, column h: {r['h']!r} is not a whole horizon")
        out[r["model"], r["metric"], int(h)] = Interval(*(_number(path, i, r, c) for c in ("mean", "lo", "hi")))
    return out


def read_planning(root, rel: str = PLANNING) -> dict:
    """{(method, boat, task, flow): {"success": Interval in %, Wilson's, "successes", "episodes",
    "final_distance", "energy", "steps"}} from ``plan/summary.csv`` (or ``rel``, a summary of its columns: the
    ceiling's)."""
    from flowmo.stats import wilson

    path, out = Path(root) / rel, {}
    for i, r in enumerate(_rows(root, rel), 1):
        n, k = _number(path, i, r, "episodes"), _number(path, i, r, "successes")
        if not (n >= 1 and 0 <= k <= n and n.is_integer() and k.is_integer()):  # not nan, not inf
            raise CompareError(f"{path}: row {i}: {r['successes']!r} successes of {r['episodes']!r} episodes")
        lo, hi = (float(x) for x in wilson(k, n))
        out[r["method"], r["boat"], r["task"], r["flow"]] = {
            "success": Interval(100 * k / n, 100 * lo, 100 * hi), "successes": int(k), "episodes": int(n),
            **{c: Interval(_number(path, i, r, c, blank_ok=True)) for c in ("final_distance", "energy", "steps")}}
    return out


def read_claims(root) -> dict:
    """{claim id: {"effect": Interval or None, "verdict", "group", "comparable", "claim"}} from ``claims.csv``."""
    path, out = Path(root) / CLAIMS, {}
    for i, r in enumerate(_rows(root, CLAIMS), 1):
        values = [_number(path, i, r, c, blank_ok=True) for c in ("effect", "effect_lo", "effect_hi")]
        out[r["id"]] = {"effect": None if math.isnan(values[0]) else Interval(*values), "verdict": r["verdict"],
                        "group": r["group"], "comparable": r["comparable"], "claim": r["claim"]}
    return out


read_manifest = run_files.read_manifest


@dataclass
class Run:
    root: Path
    prediction: dict
    planning: dict
    claims: dict
    manifest: dict


def read_run(root) -> Run:
    """A run's (or a reference's) four summaries, each checked; a ``CompareError`` names the first bad file."""
    root = Path(root)
    if not root.is_dir():
        raise CompareError(f"{root}: no such folder")
    return Run(root, read_prediction(root), read_planning(root), read_claims(root), read_manifest(root))


# ---- the comparison ---------------------------------------------------------------------------------------------

def _flat(node, prefix="") -> dict:
    if isinstance(node, dict) and node:
        out = {}
        for k in node:
            out.update(_flat(node[k], f"{prefix}.{k}" if prefix else str(k)))
        return out
    return {prefix: node}


def manifest_differences(a: dict, b: dict) -> list[tuple[str, object, object]]:
    """Every manifest entry (dotted key) whose value differs, repository, profile, machine, software and models
    first; a key one side lacks reads None there."""
    fa, fb = _flat(a), _flat(b)
    rank = {part: i for i, part in enumerate(MANIFEST_ORDER)}
    keys = sorted(set(fa) | set(fb), key=lambda k: (rank.get(k.split(".")[0], len(rank)), k))
    return [(k, fa.get(k), fb.get(k)) for k in keys if fa.get(k) != fb.get(k)]


def _show(value) -> str:
    if value is None:
        return "-"
    text = value if isinstance(value, str) else json.dumps(value)
    return text if len(text) <= 70 else text[:67] + "..."


def claims_lines(run: Run) -> list[str]:
    """The run's two summary lines of the claims check, from its ``claims.csv`` and its manifest's profile."""
    from flowmo.claims.verdicts import tally

    p = run.manifest.get("profile", {})
    n = len(p.get("training_seeds") or [0])
    profile = f"{p.get('name', 'unknown')}; {n} training seed{'s' if n > 1 else ''}"
    return tally([{"group": c["group"], "verdict": c["verdict"], "comparable": c["comparable"]}
                  for c in run.claims.values()], profile)


def _line(mark: bool, label: str, a: str, b: str) -> str:
    return f"{MARK if mark else ' '} {label}: {a} | {b}"


def _order(*names):
    """A sort key for tuples of names: each in its canonical order (``flowmo.names``), unknown names after (a
    number, a horizon, by its value)."""
    ranks = [{n: i for i, n in enumerate(group)} for group in names]

    def key(item):
        return tuple((r.get(x, len(r)), x if isinstance(x, int) else str(x)) for r, x in zip(ranks, item))
    return key


def compare(ref: Run, run: Run, horizons=(1, 20, 60), only_marked: bool = False) -> list[str]:
    """The report, line by line: the manifests' differences, both runs' claims lines, then prediction, planning
    and claims, each value as ``reference | run``, ``*`` where the two intervals do not overlap."""
    from flowmo.names import BOATS, FLOW_FAMILIES, METHODS, MODELS, TASKS

    out = [f"reference: {ref.root}", f"run:       {run.root}", "",
           "manifests, where they differ (reference | run):"]
    diffs = manifest_differences(ref.manifest, run.manifest)
    out += [f"  {k}: {_show(a)} | {_show(b)}" for k, a, b in diffs] or ["  (none: same commit, machine, versions "
                                                                       "and profile)"]
    for name, r in (("reference", ref), ("run", run)):
        out += ["", f"{name}'s claims check:", *(f"  {line}" for line in claims_lines(r))]
    out += ["", f"{MARK}: the two 95 % intervals do not overlap; -: no value on that side", ""]
    counts = []

    def section(title: str, short: str, lines: list, note: str = "", counted: tuple | None = None):
        counts.append((short, *(counted or (sum(m for m, *_ in lines), len(lines)))))
        out.extend([f"{title} (reference | run){note}:",
                    *(f"  {_line(*x)}" for x in lines if x[0] or not only_marked), ""])

    # prediction: the chosen horizons shown; marks counted over every horizon
    keys = sorted(set(ref.prediction) | set(run.prediction), key=_order(MODELS, ("position", "heading"), ()))
    lines, every = [], []
    for key in keys:
        a, b = ref.prediction.get(key), run.prediction.get(key)
        m, metric, h = key
        unit = "m" if metric == "position" else "rad"
        item = (marked(a, b), f"{m:7s} {metric}@{h:<3d} [{unit}]", a.text() if a else "-", b.text() if b else "-")
        every.append(item[0])
        if h in horizons:
            lines.append(item)
    section("prediction error, mean [95 % interval]", "prediction", lines,
            f"; h = {', '.join(map(str, horizons))} shown, {sum(every)} of {len(every)} values over every horizon "
            "marked", counted=(sum(every), len(every)))
    # planning: every row of the summary, each method and boat's whole grid (task = flow = all) first
    grid = _order(METHODS, BOATS, ("all", *TASKS), ("all", *FLOW_FAMILIES))
    keys = sorted(set(ref.planning) | set(run.planning), key=lambda k: (grid(k)[:2], k[3] != "all", grid(k)[2:]))

    def success(cell):
        return "-" if cell is None else f"{cell['success'].text('{:.1f}')} ({cell['successes']}/{cell['episodes']})"

    lines = []
    for key in keys:
        a, b = ref.planning.get(key), run.planning.get(key)
        lines.append((marked(a and a["success"], b and b["success"]), f"{key[0]:14s} {key[1]:8s} {key[2]}/{key[3]}",
                      success(a), success(b)))
    section("planning success % [95 % Wilson] (successes/episodes)", "planning", lines)
    lines = []
    for key in (k for k in keys if k[2:] == ("all", "all")):
        a, b = ref.planning.get(key), run.planning.get(key)
        for q, fmt in (("final_distance", "{:.3f}"), ("energy", "{:.2f}"), ("steps", "{:.1f}")):
            lines.append((False, f"{key[0]:14s} {key[1]:8s} {q}", a[q].text(fmt) if a else "-",
                          b[q].text(fmt) if b else "-"))
    out.extend(["planning, Table 1's other columns, means (the summary holds no interval for them; reference | run):",
                *(f"  {_line(*x)}" for x in lines if not only_marked), ""])
    # claims: every claim's effect and verdict
    def effect(c):
        if c is None:
            return "-"
        return f"{c['effect'].text('{:.3g}') if c['effect'] else 'no effect'}, {c['verdict']}"

    lines = [(marked(a and a["effect"], b and b["effect"]), cid, effect(a), effect(b))
             for cid in [*ref.claims, *(c for c in run.claims if c not in ref.claims)]
             for a, b in [(ref.claims.get(cid), run.claims.get(cid))]]
    changed = sum(1 for c in ref.claims if c in run.claims and ref.claims[c]["verdict"] != run.claims[c]["verdict"])
    section("claims: effect [95 % interval], verdict", "claims", lines, f"; {changed} verdict(s) differ")
    out.append("marked: " + "; ".join(f"{short} {k} of {n}" for short, k, n in counts))
    return out


#: The manifest's machine fields that make two runs "of one kind": the float32 kernels, and so a training's bytes,
#: follow them. A field missing from either manifest (an older one's) is not compared.
KIND_FIELDS = ("arch", "cpu", "cpu_mhz", "torch_cpu_capability", "vector_flags")


def same_kind(ref: Run, run: Run) -> bool:
    """Whether the two runs ran on one kind of machine (``KIND_FIELDS``)."""
    a, b = ref.manifest.get("machine", {}), run.manifest.get("machine", {})
    return all(a[k] == b[k] for k in KIND_FIELDS if k in a and k in b)


def _inside(ref: Interval | None, run: Interval | None, strict: bool) -> bool | None:
    """The run's value against the reference's: on one machine kind (``strict``) the same value, as its CSV
    writes it (one kind trains the same models, and everything after training is deterministic given them, so
    any difference is a different run, however small against the interval); across kinds the two 95 % intervals
    overlapping. None where either side has no value, or across kinds no interval."""
    if ref is None or run is None or math.isnan(run.value) or math.isnan(ref.value):
        return None
    if strict:
        return run.value == ref.value
    return overlap(ref, run)


def outside_tolerance(ref: Run, run: Run) -> tuple[bool, list[str]]:
    """Whether the runs are of one kind, and every value of the run outside its tolerance against the reference
    (``_inside``): each model's error at every horizon, each method's success per boat, task and flow family, each
    claim's effect; a value on one side only counts as outside."""
    strict, out = same_kind(ref, run), []

    def check(label, a, b):
        if (a is None) != (b is None):
            out.append(f"{label}: only in the {'reference' if b is None else 'run'}")
        elif _inside(a, b, strict) is False:
            out.append(f"{label}: {b.text()} against the reference's {a.text()}")

    for key in sorted(set(ref.prediction) | set(run.prediction), key=str):
        check(f"prediction {key[0]} {key[1]}@{key[2]}", ref.prediction.get(key), run.prediction.get(key))
    for key in sorted(set(ref.planning) | set(run.planning), key=str):
        a, b = ref.planning.get(key), run.planning.get(key)
        check(f"planning {'/'.join(key)} success %", a and a["success"], b and b["success"])
    for cid in [*ref.claims, *(c for c in run.claims if c not in ref.claims)]:
        a, b = ref.claims.get(cid), run.claims.get(cid)
        check(f"claim {cid} effect", a and a["effect"], b and b["effect"])
    return strict, out


def tolerance_lines(ref: Run, run: Run) -> tuple[list[str], int]:
    """The tolerance's verdict as lines, and how many values fall outside it."""
    strict, bad = outside_tolerance(ref, run)
    rule = ("one machine kind: each of the run's values the reference's, and each of its files the reference's "
            "bytes" if strict else
            "different machine kinds: each value's 95 % interval overlapping the reference's")
    files = file_differences(ref, run)
    if strict:
        bad = bad + files
    lines = [f"tolerance ({rule}): {len(bad)} value(s) or file(s) outside"] + [f"  outside: {b}" for b in bad]
    if files and not strict:
        lines.append(f"files of other bytes than the reference's (expected across kinds, not judged): {len(files)}")
    return lines, len(bad)


def mcnemar_lines(root) -> list[str]:
    """Where ``root`` has ``plan/episodes.csv``: the exact McNemar test of each learned method against FlowMo-WM
    on the same episodes, per boat; else nothing."""
    import numpy as np

    from flowmo.io import read_csv_rows
    from flowmo.names import BOATS, MODELS
    from flowmo.stats import mcnemar

    path = Path(root) / "plan" / "episodes.csv"
    if not path.is_file():
        return []
    _, rows = read_csv_rows(path, CompareError)
    succ: dict = {}
    for r in rows:
        succ.setdefault((r["method"], r["boat"]), {})[r["task"], r["flow"], int(r["episode"])] = r["success"] == "1"
    out = [f"{root}: exact McNemar test against FlowMo-WM on the same episodes (method-only / FlowMo-WM-only wins)"]
    for m in MODELS[1:]:
        for boat in BOATS:
            ref, other = succ.get(("flowmo", boat)), succ.get((m, boat))
            if ref and other and set(ref) == set(other):
                keys = sorted(ref)
                t = mcnemar(np.array([other[k] for k in keys]), np.array([ref[k] for k in keys]))
                out.append(f"  {m:7s} {boat:8s}: {t['a_only']} / {t['b_only']}, p = {t['p']:.3g}")
    return out


def reference_paths(results) -> list[str]:
    """The files of ``results`` a reference keeps (paths below it): ``REFERENCE_FILES``, the ``REFERENCE_EXTRA``
    that the run made, and its model files (``models/<model>.pt``, those its manifest names)."""
    results = Path(results)
    models = sorted(Path(p).name for p in read_manifest(results).get("models", {})
                    if Path(p).parent.as_posix().endswith(f"results/{MODELS_DIR}"))
    return [*REFERENCE_FILES, *(rel for rel in REFERENCE_EXTRA if (results / rel).is_file()),
            *(f"{MODELS_DIR}/{name}" for m in models
              for name in (m, m.removesuffix(".pt") + METRICS_SUFFIX))]


def save_reference(results, dest) -> list[tuple[str, int]]:
    """Copy a run's summaries and models (``reference_paths``; the four ``REFERENCE_FILES`` checked first) from
    ``results`` into ``dest``, mirroring their paths, and remove any file of an earlier reference there that this
    run did not make; returns (path, bytes) of each file copied."""
    from flowmo.io import atomic_write_bytes

    results, dest = Path(results), Path(dest)
    read_run(results)  # every file present and readable before any is copied
    if dest.resolve() == results.resolve():
        raise CompareError(f"{dest}: is the run's own folder")
    paths = reference_paths(results)
    for rel in paths:
        if not (results / rel).is_file():
            raise CompareError(f"{results / rel}: missing (the manifest names it)")
    saved = []
    for rel in paths:
        data = (results / rel).read_bytes()
        atomic_write_bytes(dest / rel, data)
        saved.append((rel, len(data)))
    kept = {*REFERENCE_FILES, *REFERENCE_EXTRA}
    for old in [*(dest / rel for rel in kept), *(dest / MODELS_DIR).glob("*")]:
        if old.is_file() and old.relative_to(dest).as_posix() not in paths:
            old.unlink()
    return saved


def file_differences(ref: Run, run: Run) -> list[str]:
    """The reference's other files (``reference_paths`` less the ``REFERENCE_FILES``, whose values are judged one
    by one, the ``DESCRIBED`` and the training metrics, which hold times; and those an older reference did not
    keep) whose bytes the run's differ from, or that the run lacks, one line each."""
    out = []
    for rel in reference_paths(ref.root):
        if rel in (*REFERENCE_FILES, *DESCRIBED) or rel.endswith(METRICS_SUFFIX) or not (ref.root / rel).is_file():
            continue
        mine = run.root / rel
        if not mine.is_file():
            out.append(f"{rel}: only in the reference")
        elif mine.read_bytes() != (ref.root / rel).read_bytes():
            out.append(f"{rel}: other bytes than the reference's")
    return out


def code_lines(ref: Run, root=None) -> list[str]:
    """How many of the code files the reference's manifest hashed (``flowmo.manifest.code``) differ from this
    checkout's, and which (at most 10 named)."""
    from flowmo.manifest import REPO_ROOT, code_differences

    recorded = ref.manifest.get("code")
    if not recorded:
        return ["code: the reference's manifest records no code hashes (made before they were recorded)"]
    d = code_differences(recorded, REPO_ROOT if root is None else root)
    names = [*d["changed"], *d["missing"], *d["added"]]
    head = (f"code: {len(names)} of the reference's {len(recorded['files'])} files of "
            f"{', '.join(recorded['folders'])} differ from this checkout's ({len(d['changed'])} changed, "
            f"{len(d['missing'])} missing here, {len(d['added'])} added here)")
    return [head, *(f"  {n}" for n in names[:10]), *([f"  ... and {len(names) - 10} more"] if len(names) > 10 else [])]
