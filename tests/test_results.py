"""`flowmo.results.load`: a run's or a reference's summaries as pandas DataFrames of the documented columns and
dtypes, on the shipped reference and the test profile's run; a missing or malformed file refused, naming it and
the rule that makes it."""

import shutil

import pandas as pd
import pytest

from flowmo.config import REPO_ROOT
from flowmo.names import BOATS, METHODS, MODELS
from flowmo.results import TABLES, ResultsError, load


def assert_documented(run):
    for name, table in TABLES.items():
        df = getattr(run, name)
        assert isinstance(df, pd.DataFrame) and len(df) > 0, name
        assert list(df.columns) == list(table.columns), name
        assert {c: str(t) for c, t in df.dtypes.items()} == table.columns, name
        assert table.doc and table.stage
    assert run.manifest["format"] == "flowmo-run-manifest"


def test_each_tables_columns_are_its_writers():
    from flowmo.claims.report import COLUMNS as CLAIMS
    from flowmo.evaluate import COLUMNS as ERRORS
    from flowmo.ood import SUMMARY_COLUMNS as OOD
    from flowmo.plan.calibration import CALIBRATION_COLUMNS
    from flowmo.plan.cell import CSV_COLUMNS, SUMMARY_COLUMNS
    from flowmo.probes import COLUMNS as PROBES

    writers = {"prediction": ("model", *ERRORS), "ablation": ("context", *ERRORS), "probes": PROBES,
               "planning": SUMMARY_COLUMNS, "episodes": CSV_COLUMNS, "ceiling": SUMMARY_COLUMNS, "ood": OOD,
               "los_calibration": CALIBRATION_COLUMNS, "claims": CLAIMS}
    assert set(writers) == set(TABLES)
    for name, columns in writers.items():
        assert tuple(TABLES[name].columns) == tuple(columns), name


def test_the_shipped_reference_loads_with_every_table_documented():
    run = load(REPO_ROOT / "reference" / "default")
    assert_documented(run)
    assert set(run.prediction["model"]) == set(MODELS) and set(run.planning["method"]) == set(METHODS)
    # the planning table pivots by method and boat, as docs/usage.md's example does
    grid = run.planning.query("task == 'all' and flow == 'all'")
    table = grid.pivot_table(index="method", columns="boat", values="success_pct")
    assert list(table.columns) == sorted(BOATS) and len(table) == len(METHODS)
    # every episode is counted in the summary's whole-grid rows
    summary = {(r.method, r.boat): (r.episodes, r.successes) for r in grid.itertuples()}
    episodes = run.episodes.groupby(["method", "boat"])["success"].agg(["size", "sum"])
    assert {k: (int(v["size"]), int(v["sum"])) for k, v in episodes.iterrows()} == summary


def test_the_test_runs_results_load(workdir):
    assert_documented(load(workdir / "results"))


def test_a_missing_or_malformed_table_is_refused_naming_the_file_and_its_rule(tmp_path):
    src = REPO_ROOT / "reference" / "default"
    run = tmp_path / "run"
    shutil.copytree(src, run, ignore=shutil.ignore_patterns("models"))
    (run / "eval" / "probes.csv").unlink()
    with pytest.raises(ResultsError, match=r"eval/probes\.csv: missing \(the probes rule makes it"):
        load(run)
    shutil.copy(src / "eval" / "probes.csv", run / "eval" / "probes.csv")
    path = run / "plan" / "episodes.csv"
    lines = path.read_text().splitlines()
    head, first = lines[0].split(","), lines[1].split(",")
    first[head.index("success")] = "maybe"
    path.write_text("\n".join([lines[0], ",".join(first), *lines[2:]]) + "\n")
    with pytest.raises(ResultsError, match=r"episodes\.csv: row 1, column success: 'maybe' is not 1/0 or yes/no"):
        load(run)
    first[head.index("success")] = "1"
    first[head.index("steps")] = "12.5"
    path.write_text("\n".join([lines[0], ",".join(first), *lines[2:]]) + "\n")
    with pytest.raises(ResultsError, match=r"row 1, column steps: '12\.5' is not a whole number"):
        load(run)
    with pytest.raises(ResultsError, match="no such folder"):
        load(tmp_path / "nowhere")


def test_the_notebook_example_of_docs_usage_runs_and_draws(tmp_path, monkeypatch, capsys):
    import matplotlib

    matplotlib.use("Agg")
    text = (REPO_ROOT / "docs" / "usage.md").read_text()
    start = text.index("```python\nimport matplotlib.pyplot as plt")
    code = text[start + len("```python\n"):text.index("```", start + 10)]
    assert len(code.strip().splitlines()) <= 10
    monkeypatch.chdir(REPO_ROOT)
    code = code.replace('plt.savefig("prediction.png")', f'plt.savefig("{tmp_path / "prediction.png"}")')
    exec(compile(code, "docs/usage.md", "exec"), {})
    printed = capsys.readouterr().out
    assert "flowmo" in printed and "twin" in printed and "triangle" in printed
    assert (tmp_path / "prediction.png").stat().st_size > 10_000
