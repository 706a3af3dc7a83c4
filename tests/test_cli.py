"""The `flowmo` command: one verb per stage of flowmo.stages, dispatched from the table, refusing bad calls."""

import importlib
import inspect

import pytest

from flowmo.cli import main
from flowmo.config import REPO_ROOT
from flowmo.stages import STAGES


@pytest.mark.parametrize("stage", sorted(STAGES))
def test_every_stage_names_a_function_that_takes_its_config_and_identities(stage):
    st = STAGES[stage]
    module, name = st.function.split(":")
    params = inspect.signature(getattr(importlib.import_module(module), name)).parameters
    assert ("cfg" in params) == bool(st.sections), "a function takes cfg exactly when its stage reads config"
    assert set(st.ids) <= set(params), f"{stage}: identities {st.ids} are the function's arguments"


def test_a_wrong_input_name_is_refused_naming_what_the_stage_takes(tmp_path, capsys):
    rc = main(["tab-params", "--in", f"parms={tmp_path}/p.csv", "--out", f"tex={tmp_path}/p.tex",
               "--out", f"md={tmp_path}/p.md"])
    err = capsys.readouterr().err
    assert rc == 2 and "unknown input or output parms (it takes params, tex, md)" in err, err
    assert main(["tab-params", "--in", "params", "--out", f"tex={tmp_path}/p.tex"]) == 2
    assert "is not KEY=PATH" in capsys.readouterr().err


def test_a_verb_that_reads_config_needs_one(tmp_path, capsys, monkeypatch):
    monkeypatch.delenv("FLOWMO_RUN_CONFIG", raising=False)
    rc = main(["generate-dataset", "--split", "test", "--out", f"dataset={tmp_path}/d"])
    assert rc == 2 and "no config: give --configfile" in capsys.readouterr().err
    assert not (tmp_path / "d").exists()
    bad = tmp_path / "bad.yaml"
    bad.write_text("seed: [1]\n")
    assert main(["generate-dataset", "--split", "test", "--out", f"dataset={tmp_path}/d", "--configfile",
                 str(REPO_ROOT / "config" / "config.yaml"), "--configfile", str(bad)]) == 2
    assert "config key seed" in capsys.readouterr().err
