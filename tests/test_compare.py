"""A run's summaries beside a reference's (flowmo.compare, `flowmo compare`), on planted summary folders:
each written by the results' own writers (the prediction table by ``gather_prediction``, the planning summary by
``summarize`` from planted cell CSVs, the claims CSV in ``flowmo.claims.report``'s columns), so every value, and
so every mark, is known. No workflow run."""

import json

import pytest

import flowmo.compare as cmp
from flowmo.claims.report import COLUMNS as CLAIMS_COLUMNS
from flowmo.cli import main as flowmo
from flowmo.compare import (
    CLAIMS,
    COLUMNS,
    MANIFEST,
    MARK,
    PLANNING,
    PREDICTION,
    REFERENCE_EXTRA,
    REFERENCE_FILES,
    CompareError,
    Interval,
    compare,
    marked,
    overlap,
    read_run,
    save_reference,
)
from flowmo.config import REPO_ROOT
from flowmo.evaluate import COLUMNS as METRIC_COLUMNS
from flowmo.evaluate import gather_prediction
from flowmo.io import write_csv
from flowmo.manifest import FORMAT, manifest_text
from flowmo.plan.cell import CSV_COLUMNS, SUMMARY_COLUMNS, summarize


def compare_runs(*argv) -> int:
    """`flowmo compare ARGV...`'s exit status."""
    return flowmo(["compare", *argv])

H = 60
PLANTED_MODELS = ("flowmo", "lewm")
PLANTED_METHODS = ("flowmo", "lewm", "pid_los")
PLANTED_TASKS = ("reach", "square")
PLANTED_FLOWS = ("uniform", "vortex")
PER_CELL = 10
#: Each planted method's successes in every cell of 10 episodes.
SUCCESSES = {"flowmo": 6, "lewm": 4, "pid_los": 0}
#: Each planted claim: group, verdict, effect, effect_lo, effect_hi, comparable.
PLANTED_CLAIMS = {
    "lowest_pos20": ("Prediction", "reproduced", "0.1", "0.05", "0.15", "yes"),
    "probe_momentum": ("Probes", "direction", "0.6", "0.5", "0.7", "no"),
    "table1_flowmo_twin": ("Table 1", "reproduced", "12.5", "8", "17", "yes"),
    "no_effect_claim": ("Planning", "inconclusive", "", "", "", "no"),
}


def planted_manifest(**parts) -> dict:
    """A run manifest (``flowmo.manifest``'s layout) with ``parts`` replacing its top-level parts."""
    m = {"format": FORMAT, "version": 1,
         "repository": {"commit": "a" * 40, "clean": True, "changes": [], "reason": None},
         "profile": {"name": "test", "files": ["config/config.yaml", "config/test.yaml"], "fingerprint": "0" * 16,
                     "files_give_fingerprint": True, "training_seeds": [0]},
         "machine": {"system": "Linux", "arch": "x86_64", "cpu": "Planted CPU", "cores": 2, "avx2": True,
                     "avx512": False, "vector_flags": ["avx", "avx2"], "torch_cpu_capability": "AVX2", "gpus": None},
         "software": {"python": "3.11.7", "torch": "2.0.0", "numpy": "2.0.0", "snakemake": "9.0.0",
                      "flowmo": "0.1.0"},
         "models": {}}
    m.update(parts)
    return m


def planted_run(root, prediction=None, successes=None, claims=None, manifest=None):
    """A results folder with the four summaries (and the files beside them that a real run has: each model's
    prediction CSV, the prediction summary, the planning cells and episodes).

    ``prediction``: {(model, metric, h): (mean, lo, hi)} over the planted values (mean 0.1 + h / 100 for
    position, half that for heading, lewm's 0.2 above, each +- 0.02); ``successes``: {(method, task, flow): k} over
    SUCCESSES; ``claims``: {id: PLANTED_CLAIMS tuple} over PLANTED_CLAIMS; ``manifest``: its top-level parts."""
    prediction, successes, claims = prediction or {}, successes or {}, {**PLANTED_CLAIMS, **(claims or {})}
    files = []
    for i, model in enumerate(PLANTED_MODELS):
        rows = []
        for metric, scale in (("position", 1.0), ("heading", 0.5)):
            for h in range(1, H + 1):
                mean = scale * (0.1 + h / 100) + 0.2 * i
                mean, lo, hi = prediction.get((model, metric, h), (mean, mean - 0.02, mean + 0.02))
                rows.append([model, h, metric, f"{mean:.6f}", f"{lo:.6f}", f"{hi:.6f}"])
        files.append(root / "eval" / "prediction" / f"{model}.csv")
        write_csv(files[-1], ("model", *METRIC_COLUMNS), rows)
    gather_prediction(*files, table=root / PREDICTION, summary=root / "eval" / "prediction_summary.csv")
    cells = []
    for method in PLANTED_METHODS:
        for task in PLANTED_TASKS:
            for flow in PLANTED_FLOWS:
                k = successes.get((method, task, flow), SUCCESSES[method])
                rows = [[method, "twin", task, flow, e, int(e < k), f"{0.5 + e / 10:.4f}", f"{1 + e:.3f}", 100 + e]
                        for e in range(PER_CELL)]
                cells.append(root / "plan" / method / "twin" / task / f"{flow}.csv")
                write_csv(cells[-1], CSV_COLUMNS, rows)
    summarize(*cells, summary=root / PLANNING, episodes=root / "plan" / "episodes.csv")
    rows = [[cid, group, verdict, f"planted claim {cid}", effect, lo, hi, comparable, "", "", "", "planted", "none"]
            for cid, (group, verdict, effect, lo, hi, comparable) in claims.items()]
    write_csv(root / CLAIMS, CLAIMS_COLUMNS, rows)
    (root / MANIFEST).write_text(manifest_text(planted_manifest(**(manifest or {}))))
    return root


@pytest.fixture
def reference(tmp_path):
    return planted_run(tmp_path / "reference")


def value_lines(lines) -> list[str]:
    """The report's value lines (``  <mark> label: reference | run``)."""
    return [line for line in lines if line[:4] in (f"  {MARK} ", "    ") and " | " in line and ": " in line]


def marked_lines(lines) -> list[str]:
    return [line for line in lines if line.startswith(f"  {MARK} ")]


def counts(lines) -> str:
    return next(line for line in lines if line.startswith("marked: "))


# ---- the files' columns -------------------------------------------------------------------------------------

def test_the_columns_compare_requires_are_the_writers_columns():
    """Each CSV's required columns are its writer's: the prediction table's exactly (``gather_prediction``
    writes ("model", *evaluate.COLUMNS)), and the planning summary's and the claims CSV's a subset of their
    writers' tuples, in the writers' order."""
    assert set(COLUMNS) == {PREDICTION, PLANNING, CLAIMS}
    assert set(REFERENCE_FILES) == {*COLUMNS, MANIFEST}
    assert COLUMNS[PREDICTION] == ("model", *METRIC_COLUMNS)
    for rel, writer in ((PLANNING, SUMMARY_COLUMNS), (CLAIMS, CLAIMS_COLUMNS)):
        assert set(COLUMNS[rel]) <= set(writer), (rel, set(COLUMNS[rel]) - set(writer))
        assert tuple(c for c in writer if c in COLUMNS[rel]) == COLUMNS[rel], rel


def test_the_planted_run_is_read_as_its_writers_wrote_it(reference):
    run = read_run(reference)
    assert len(run.prediction) == len(PLANTED_MODELS) * 2 * H
    assert run.prediction["flowmo", "position", 20] == Interval(0.3, 0.28, 0.32)
    assert run.prediction["lewm", "heading", 60] == Interval(0.55, 0.53, 0.57)
    # per method: the whole grid, each task and each flow family (summarize's rows)
    assert len(run.planning) == len(PLANTED_METHODS) * (1 + len(PLANTED_TASKS) + len(PLANTED_FLOWS))
    cell = run.planning["flowmo", "twin", "all", "all"]
    assert (cell["successes"], cell["episodes"]) == (6 * 4, PER_CELL * 4)
    assert cell["success"].value == pytest.approx(60.0) and cell["success"].lo < 60 < cell["success"].hi
    assert cell["steps"].value == pytest.approx(102.5) and not cell["steps"].has_interval  # successes' mean
    assert run.planning["pid_los", "twin", "reach", "all"]["energy"].text() == "-"  # no success: no mean
    assert run.claims["lowest_pos20"]["effect"] == Interval(0.1, 0.05, 0.15)
    assert run.claims["no_effect_claim"]["effect"] is None
    assert run.manifest["format"] == FORMAT


# ---- refusing a missing or malformed summary --------------------------------------------------------------------

@pytest.mark.parametrize("rel", REFERENCE_FILES)
def test_a_missing_summary_is_refused_naming_it(reference, rel):
    (reference / rel).unlink()
    with pytest.raises(CompareError, match="missing") as e:
        read_run(reference)
    assert str(reference / rel) in str(e.value)


def _replace(old, new):
    def edit(text):
        assert old in text, old
        return text.replace(old, new, 1)
    return edit


MALFORMED = {
    "a ragged row": (PREDICTION, lambda t: t + "flowmo,1,position,0.1,0.0\n", "row .* fields"),
    "a header only": (CLAIMS, lambda t: t.splitlines()[0] + "\n", "no rows"),
    "an empty file": (PLANNING, lambda t: "", "lacks the column"),
    "a mean that is no number": (PREDICTION, _replace("flowmo,20,position,0.300000", "flowmo,20,position,x"),
                                 "row 20, column mean: 'x' is not a number"),
    "a horizon that is not whole": (PREDICTION, _replace("flowmo,20,position", "flowmo,20.5,position"),
                                    "not a whole horizon"),
    "a horizon that is nan": (PREDICTION, _replace("flowmo,20,position", "flowmo,nan,position"),
                              "not a whole horizon"),
    "more successes than episodes": (PLANNING, _replace("flowmo,twin,all,all,40,24", "flowmo,twin,all,all,40,41"),
                                     "41' successes of '40' episodes"),
    "infinitely many episodes": (PLANNING, _replace("flowmo,twin,all,all,40,24", "flowmo,twin,all,all,inf,24"),
                                 "successes of 'inf' episodes"),
    "an effect that is no number": (CLAIMS, _replace(",0.1,0.05,0.15,", ",big,0.05,0.15,"), "column effect"),
    "a manifest that is no JSON": (MANIFEST, lambda t: t[:-10], "not JSON"),
    "a manifest of another format": (MANIFEST, _replace(FORMAT, "something-else"), "not a run manifest"),
}


@pytest.mark.parametrize("case", MALFORMED)
def test_a_malformed_summary_is_refused_naming_it(reference, case):
    rel, edit, message = MALFORMED[case]
    path = reference / rel
    path.write_text(edit(path.read_text()))
    with pytest.raises(CompareError, match=message) as e:
        read_run(reference)
    assert str(e.value).startswith(f"{path}: "), e.value


def test_a_summary_that_is_not_text_is_refused_naming_it(reference):
    (reference / PLANNING).write_bytes(b"\xff\xfe\x00\x81binary")
    with pytest.raises(CompareError, match="not a text CSV") as e:
        read_run(reference)
    assert str(reference / PLANNING) in str(e.value)


@pytest.mark.parametrize("rel", sorted(COLUMNS))
def test_a_summary_without_a_required_column_is_refused_naming_file_and_column(reference, rel):
    path, original = reference / rel, (reference / rel).read_text()
    for column in COLUMNS[rel]:
        header, rest = original.split("\n", 1)
        path.write_text(header.replace(column, f"not_{column}", 1) + "\n" + rest)
        with pytest.raises(CompareError, match=f"lacks the column\\(s\\) {column} ") as e:
            read_run(reference)
        assert str(path) in str(e.value)


# ---- the marks --------------------------------------------------------------------------------------------------

def test_the_marks_need_both_intervals_and_no_shared_point():
    a = Interval(1.0, 0.5, 1.5)
    assert overlap(a, Interval(2.0, 1.5, 2.5)) is True  # a shared end point overlaps
    assert not marked(a, Interval(2.0, 1.5, 2.5))
    assert overlap(a, Interval(2.0, 1.6, 2.5)) is False and marked(a, Interval(2.0, 1.6, 2.5))
    assert marked(Interval(2.0, 1.6, 2.5), a)  # symmetric
    assert overlap(a, Interval(0.9, 0.0, 2.0)) is True  # one inside the other
    for other in (None, Interval(9.0), Interval(9.0, 8.0)):  # a missing value or interval is never marked
        assert overlap(a, other) is None and overlap(other, a) is None and not marked(a, other)


def test_a_run_compared_with_itself_marks_nothing(reference, tmp_path):
    same = planted_run(tmp_path / "run")
    lines = compare(read_run(reference), read_run(same))
    assert not marked_lines(lines)
    n_planning = len(PLANTED_METHODS) * (1 + len(PLANTED_TASKS) + len(PLANTED_FLOWS))
    assert counts(lines) == (f"marked: prediction 0 of {len(PLANTED_MODELS) * 2 * H}; planning 0 of {n_planning}; "
                             f"claims 0 of {len(PLANTED_CLAIMS)}")
    assert "  (none: same commit, machine, versions and profile)" in lines
    shown = value_lines(lines)
    # each shown horizon of each model and metric, every planning row and its means, every claim
    assert len(shown) == len(PLANTED_MODELS) * 2 * 3 + n_planning + len(PLANTED_METHODS) * 3 + len(PLANTED_CLAIMS)
    for line in shown:
        left, right = line.split(": ", 1)[1].split(" | ")
        assert left == right, line
    assert "; 0 verdict(s) differ:" in "\n".join(lines)
    assert not value_lines(compare(read_run(reference), read_run(same), only_marked=True))


#: Each section's planted change beyond both intervals, and the labels of the lines it must mark.
CHANGES = {
    "prediction": ({"prediction": {("flowmo", "position", 20): (0.9, 0.85, 0.95)}},
                   ["flowmo  position@20  [m]"], "prediction 1 of 240; planning 0 of 15; claims 0 of 4"),
    # pid_los from no success to all: every one of its rows (the grid, each task, each flow family), no other's
    "planning": ({"successes": {("pid_los", t, f): PER_CELL for t in PLANTED_TASKS for f in PLANTED_FLOWS}},
                 [f"{'pid_los':14s} {'twin':8s} {t}/{f}" for t, f in (("all", "all"), ("reach", "all"),
                                                                       ("square", "all"), ("all", "uniform"),
                                                                       ("all", "vortex"))],
                 "prediction 0 of 240; planning 5 of 15; claims 0 of 4"),
    "claims": ({"claims": {"probe_momentum": ("Probes", "contradicted", "-0.6", "-0.7", "-0.5", "no")}},
               ["probe_momentum"], "prediction 0 of 240; planning 0 of 15; claims 1 of 4"),
}


@pytest.mark.parametrize("section", CHANGES)
def test_a_change_beyond_both_intervals_is_marked_and_only_marked_prints_only_it(reference, tmp_path, section):
    change, labels, tally = CHANGES[section]
    run = read_run(planted_run(tmp_path / "run", **change))
    lines = compare(read_run(reference), run)
    assert [line.split(": ", 1)[0] for line in marked_lines(lines)] == [f"  {MARK} {label}" for label in labels]
    assert counts(lines) == f"marked: {tally}"
    only = compare(read_run(reference), run, only_marked=True)
    assert value_lines(only) == marked_lines(lines)
    assert counts(only) == counts(lines)


def test_a_changed_verdict_is_counted(reference, tmp_path):
    run = planted_run(tmp_path / "run", claims=CHANGES["claims"][0]["claims"])
    text = "\n".join(compare(read_run(reference), read_run(run)))
    assert "claims: effect [95 % interval], verdict (reference | run); 1 verdict(s) differ:" in text
    assert "probe_momentum: 0.6 [0.5, 0.7], direction | -0.6 [-0.7, -0.5], contradicted" in text


def test_a_change_at_a_horizon_not_shown_is_counted_but_not_printed(reference, tmp_path):
    run = planted_run(tmp_path / "run", prediction={("lewm", "heading", 7): (2.0, 1.9, 2.1)})
    lines = compare(read_run(reference), read_run(run))
    assert not marked_lines(lines)
    assert counts(lines).startswith("marked: prediction 1 of 240;")
    assert any(line.endswith("1 of 240 values over every horizon marked:") for line in lines)
    shown = compare(read_run(reference), read_run(run), horizons=(1, 7))
    assert [line.split(": ", 1)[0] for line in marked_lines(shown)] == [f"  {MARK} lewm    heading@7   [rad]"]


def test_the_horizons_shown_come_in_increasing_order(reference):
    run = read_run(reference)
    lines = compare(run, run, horizons=(60, 1, 5, 10))
    shown = [line.split("@", 1)[1].split()[0] for line in value_lines(lines)
             if line.startswith("    flowmo  position@")]
    assert shown == ["1", "5", "10", "60"]


def test_values_whose_intervals_overlap_are_not_marked(reference, tmp_path):
    """Changes larger than one interval's half-width whose intervals still share points: a prediction mean
    moved outside the other's interval, intervals that touch, 6 against 8 successes of 10 in each cell, a claim
    whose effect moved within both intervals, and a claim with no effect on one side."""
    run = planted_run(tmp_path / "run",
                      prediction={("flowmo", "position", 20): (0.33, 0.30, 0.36),  # 0.30 [0.28, 0.32] before
                                  ("flowmo", "position", 60): (0.74, 0.72, 0.76)},  # touches 0.70 [0.68, 0.72]
                      successes={("flowmo", t, f): 8 for t in PLANTED_TASKS for f in PLANTED_FLOWS},
                      claims={"lowest_pos20": ("Prediction", "direction", "0.14", "0.09", "0.19", "yes"),
                              "table1_flowmo_twin": ("Table 1", "inconclusive", "", "", "", "yes")})
    ref, other = read_run(reference), read_run(run)
    assert ref.prediction["flowmo", "position", 20] != other.prediction["flowmo", "position", 20]
    assert ref.planning["flowmo", "twin", "all", "all"]["successes"] == 24
    assert other.planning["flowmo", "twin", "all", "all"]["successes"] == 32
    lines = compare(ref, other)
    assert not marked_lines(lines)
    assert counts(lines) == "marked: prediction 0 of 240; planning 0 of 15; claims 0 of 4"
    assert "    flowmo  position@20  [m]: 0.300 [0.280, 0.320] | 0.330 [0.300, 0.360]" in lines


def test_the_manifests_differences_come_first_in_their_order(reference, tmp_path):
    run = planted_run(tmp_path / "run", manifest={
        "software": {**planted_manifest()["software"], "torch": "2.1.0"},
        "repository": {"commit": None, "clean": None, "changes": None, "reason": "not a git checkout"}})
    lines = compare(read_run(reference), read_run(run))
    start = lines.index("manifests, where they differ (reference | run):")
    assert lines[start + 1:start + 6] == [
        "  repository.changes: [] | -", "  repository.clean: true | -", f"  repository.commit: {'a' * 40} | -",
        "  repository.reason: - | not a git checkout", "  software.torch: 2.0.0 | 2.1.0"]
    assert lines[start + 6] == ""


# ---- saving a reference -----------------------------------------------------------------------------------------

def test_save_reference_copies_the_summaries_the_run_made_which_compare_equal(reference, tmp_path):
    dest = tmp_path / "saved" / "test"
    (dest / "eval").mkdir(parents=True)
    (dest / "eval" / "probes.csv").write_text("an earlier reference's\n")  # a summary this run did not make
    saved = save_reference(reference, dest)
    extra = ["eval/prediction_summary.csv", "plan/episodes.csv"]  # the planted run's other summaries
    assert [rel for rel, _ in saved] == [*REFERENCE_FILES, *extra] and set(extra) <= set(REFERENCE_EXTRA)
    copied = sorted(p.relative_to(dest).as_posix() for p in dest.rglob("*") if p.is_file())
    assert copied == sorted([*REFERENCE_FILES, *extra])  # not the prediction CSVs or cells beside them
    assert (reference / "eval" / "prediction").is_dir() and not (dest / "eval" / "prediction").exists()
    for rel, size in saved:
        assert (dest / rel).read_bytes() == (reference / rel).read_bytes() and size == len((dest / rel).read_bytes())
    lines = compare(read_run(dest), read_run(reference))
    assert not marked_lines(lines) and "  (none: same commit, machine, versions and profile)" in lines
    for line in value_lines(lines):
        left, right = line.split(": ", 1)[1].split(" | ")
        assert left == right, line


def test_save_reference_checks_every_file_before_copying_any(reference, tmp_path):
    (reference / CLAIMS).write_text(",".join(CLAIMS_COLUMNS) + "\n")  # no rows
    dest = tmp_path / "saved"
    with pytest.raises(CompareError, match="no rows"):
        save_reference(reference, dest)
    assert not dest.exists()
    planted_run(reference)
    with pytest.raises(CompareError, match="the run's own folder"):
        save_reference(reference, reference)


# ---- flowmo compare --------------------------------------------------------------------------------------------

def test_flowmo_compare_exits_2_naming_a_missing_summary(reference, tmp_path, capsys):
    run = planted_run(tmp_path / "run")
    (run / PLANNING).unlink()
    assert compare_runs(str(reference), str(run)) == 2
    out = capsys.readouterr()
    assert out.err.startswith("flowmo compare: error: ") and str(run / PLANNING) in out.err and not out.out
    assert compare_runs("--save", str(tmp_path / "saved"), str(run)) == 2
    assert str(run / PLANNING) in capsys.readouterr().err and not (tmp_path / "saved").exists()


def test_flowmo_compare_fails_naming_each_value_outside_its_tolerance_and_marked_prints_only_marks(
        reference, tmp_path, capsys):
    run = planted_run(tmp_path / "run", **CHANGES["prediction"][0])
    assert compare_runs(str(reference), str(run)) == 1
    full = capsys.readouterr().out.splitlines()
    assert [line.split(": ", 1)[0] for line in marked_lines(full)] == [f"  {MARK} flowmo  position@20  [m]"]
    # each folder holds plan/episodes.csv: lewm's exact McNemar test against FlowMo-WM on the same episodes
    assert f"{reference}: exact McNemar test against FlowMo-WM on the same episodes " \
           "(method-only / FlowMo-WM-only wins)" in full
    # one machine kind (the planted manifests agree): the run's value outside the reference's interval
    # and the prediction summary, written from the same values, is not the reference's bytes
    assert full[-3:] == ["tolerance (one machine kind: each of the run's values the reference's, and each of its "
                         "files the reference's bytes): 2 value(s) or file(s) outside",
                         "  outside: prediction flowmo position@20: 0.900 [0.850, 0.950] against the reference's "
                         "0.300 [0.280, 0.320]",
                         "  outside: eval/prediction_summary.csv: other bytes than the reference's"]
    assert compare_runs(str(reference), str(run), "--marked") == 1
    only = capsys.readouterr().out.splitlines()
    assert value_lines(only) == marked_lines(full)


def test_flowmo_compare_passes_a_run_against_itself_and_fails_on_a_planted_success_change(reference, tmp_path,
                                                                                          capsys):
    assert compare_runs(str(reference), str(reference)) == 0
    assert capsys.readouterr().out.splitlines()[-1].endswith(": 0 value(s) or file(s) outside")
    # FlowMo-WM's twin success 10 points lower in every cell: 5 of 10 episodes where the reference has 6
    run = planted_run(tmp_path / "run", successes={("flowmo", t, f): SUCCESSES["flowmo"] - 1
                                                   for t in PLANTED_TASKS for f in PLANTED_FLOWS})
    assert compare_runs(str(reference), str(run)) == 1
    out = [line for line in capsys.readouterr().out.splitlines() if line.startswith("  outside: ")]
    assert out[-1] == "  outside: plan/episodes.csv: other bytes than the reference's"  # the episodes behind them
    assert out[:-1] and all(line.startswith("  outside: planning flowmo/twin/") for line in out[:-1])
    assert any(line.startswith("  outside: planning flowmo/twin/all/all success %: 50.0") for line in out)


def test_across_machine_kinds_the_tolerance_is_the_intervals_overlap(reference, tmp_path, capsys):
    """On another kind (its manifest's CPU differs), a value whose interval overlaps the reference's passes; the
    marks (intervals that do not overlap) fail. On one kind, any value that moved fails."""
    machine = {**planted_manifest()["machine"], "cpu": "Another CPU"}
    near = planted_run(tmp_path / "near", prediction={("flowmo", "position", 20): (0.33, 0.31, 0.35)},
                       manifest={"machine": machine})
    assert compare_runs(str(reference), str(near)) == 0
    assert "different machine kinds: each value's 95 % interval overlapping" in capsys.readouterr().out
    same = planted_run(tmp_path / "same", prediction={("flowmo", "position", 20): (0.33, 0.31, 0.35)})
    assert compare_runs(str(reference), str(same)) == 1, "on one kind, any value that moved"
    far = planted_run(tmp_path / "far", manifest={"machine": machine}, **CHANGES["prediction"][0])
    assert compare_runs(str(reference), str(far)) == 1


def test_flowmo_compare_save_writes_a_reference_that_compares_equal(reference, tmp_path, capsys):
    dest = tmp_path / "reference-saved" / "test"
    assert compare_runs("--save", str(dest), str(reference)) == 0
    out = capsys.readouterr().out.splitlines()
    assert [line.split(":", 1)[0] for line in out] == [str(dest / rel) for rel in REFERENCE_FILES] + [
        str(dest / rel) for rel in ("eval/prediction_summary.csv", "plan/episodes.csv")]
    assert compare_runs(str(dest), str(reference), "--marked") == 0
    lines = capsys.readouterr().out.splitlines()
    assert not marked_lines(lines) and counts(lines).startswith("marked: prediction 0 of 240;")
    assert json.loads((dest / MANIFEST).read_text()) == planted_manifest()
    assert cmp.read_manifest(dest) == cmp.read_manifest(reference)


def test_the_shipped_reference_is_a_whole_default_run_of_this_checkouts_claims():
    """``reference/default/`` reads as a run: its four summaries are well formed, its manifest names the default
    profile and a clean tree, and it holds every model, method and claim that this checkout's run would."""
    from flowmo.claims.catalogue import claims
    from flowmo.names import METHODS, MODELS

    ref = read_run(REPO_ROOT / "reference" / "default")
    assert ref.manifest["profile"]["name"] == "default" and ref.manifest["repository"]["clean"] is True
    assert {key[0] for key in ref.prediction} == set(MODELS)
    assert {key[0] for key in ref.planning} == set(METHODS)
    assert set(ref.claims) == {c.id for c in claims()}, "the reference is stale: save it again"
