"""A table's, figure's, the numbers' and the claims' rule depends on the code its job runs: flowmo.stages.module_files,
found from the code, holds every project module that importing the stage's module loads."""

import json
import subprocess
import sys

import pytest

from flowmo.figures import entries
from flowmo.stages import PACKAGE, STAGES, module_files

CODE_STAGES = [*entries(), "paper_numbers", "claims", "manifest", "summary"]


def loaded(module: str) -> set[str]:
    """The project modules a fresh interpreter has loaded after importing ``module``."""
    code = f"import sys, json, {module}; print(json.dumps(sorted(m for m in sys.modules if m.startswith('flowmo'))))"
    proc = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    return set(json.loads(proc.stdout))


def as_files(names: set[str]) -> set[str]:
    out = set()
    for name in names:
        base = PACKAGE.parent.joinpath(*name.split("."))
        path = base.with_suffix(".py") if base.with_suffix(".py").is_file() else base / "__init__.py"
        out.add(str(path.relative_to(PACKAGE.parent)))
    return out


@pytest.mark.parametrize("stage", CODE_STAGES)
def test_module_files_hold_every_project_module_the_stage_loads(stage):
    module = STAGES[stage].function.split(":")[0]
    static = {str(p.relative_to(PACKAGE.parent)) for p in module_files(module)}
    assert as_files(loaded(module)) <= static
    assert f"{module.replace('.', '/')}.py" in static


def test_module_files_follow_imports_through_other_modules_and_inside_functions(tmp_path, monkeypatch):
    import flowmo.stages as stages

    pkg = tmp_path / "flowmo"
    (pkg / "sub").mkdir(parents=True)
    (pkg / "__init__.py").write_text("")
    (pkg / "sub" / "__init__.py").write_text("")
    (pkg / "a.py").write_text("from flowmo.sub import b\n")
    (pkg / "sub" / "b.py").write_text("def f():\n    from . import c\n    import numpy\n")
    (pkg / "sub" / "c.py").write_text("x = 1\n")
    (pkg / "d.py").write_text("")  # imported by no one
    monkeypatch.setattr(stages, "PACKAGE", pkg)
    got = {str(p.relative_to(tmp_path)) for p in module_files("flowmo.a")}
    assert got == {"flowmo/__init__.py", "flowmo/a.py", "flowmo/sub/__init__.py", "flowmo/sub/b.py",
                   "flowmo/sub/c.py"}
