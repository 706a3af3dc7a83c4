"""The registries: a world model is its module plus one entry of ``flowmo.names.MODEL_REGISTRY`` and its
``models.<name>`` config section, and everything downstream (training, prediction, planning, tables, figures,
the paper's numbers, the claims) takes it from there."""

import csv
import os
import subprocess
import sys

import pytest
from conftest import QUICK_PROFILE, REPO_MARK, checkout_copy, snakemake

from flowmo.claims.catalogue import claims
from flowmo.names import (
    COLORS,
    DIAGNOSTICS,
    LABELS,
    MACROS,
    METHODS,
    MODEL_REGISTRY,
    MODELS,
    PAPER_METHODS,
    PAPER_MODELS,
)

#: A small world model of its own: the current frame's embedding, a linear latent and a residual MLP step.
TOY_MODULE = '''"""A toy world model: the current frame's latent rolled forward by a residual MLP."""

import torch
from torch import nn

from flowmo.models.base import WorldModel
from flowmo.models.layers import Encoder, PoseHead, mlp


class ToyWM(WorldModel):
    offsets = (0,)

    def __init__(self, cfg: dict):
        super().__init__()
        self.encoder = Encoder(tuple(cfg["channels"]), cfg["embed"])
        self.proj = nn.Linear(cfg["embed"], cfg["latent"])
        self.step = mlp([cfg["latent"] + 3, cfg["latent"], cfg["latent"]])
        self.head = PoseHead(cfg["latent"], cfg["head_hidden"])

    def encode_embeddings(self, emb, hist_actions):
        return self.proj(emb[:, 0])

    def rollout(self, state, fut_actions, context="inferred", perm=None):
        self._no_context(context)
        z, latents = state, [state]
        for h in range(fut_actions.shape[1]):
            z = z + self.step(torch.cat([z, fut_actions[:, h]], dim=-1))
            latents.append(z)
        return self.head(torch.stack(latents, dim=1)), {}
'''


def test_every_method_has_its_label_colour_and_macro_from_one_registry():
    assert MODELS == tuple(MODEL_REGISTRY) and METHODS[:len(MODELS)] == MODELS
    assert PAPER_MODELS == ("flowmo", "lewm", "rssm", "tdmpc2"), "the paper's comparison set, FlowMo-WM first"
    assert set(PAPER_METHODS) <= set(METHODS)
    every = METHODS + DIAGNOSTICS
    assert not set(DIAGNOSTICS) & set(METHODS), "a diagnostic is not one of the grid's methods"
    for m in every:
        assert LABELS[m] and COLORS[m].startswith("#") and MACROS[m].isalpha(), m
    assert len(set(COLORS.values())) == len(every) and len(set(MACROS.values())) == len(every)
    assert set(LABELS) == set(every), "one label per method and diagnostic"


def _register_toy(repo):
    (repo / "src/flowmo/models/toy.py").write_text(TOY_MODULE)
    names = repo / "src/flowmo/names.py"
    text = names.read_text()
    end = text.index("\n", text.index('    "tdmpc2": Model(')) + 1
    names.write_text(text[:end] + '    "toy": Model("Toy WM", "#000000", "Toy", "flowmo.models.toy:ToyWM"),\n'
                     + text[end:])
    config = repo / "config/config.yaml"
    text = config.read_text()
    end = text.index("\n", text.index("    simnorm_group:")) + 1
    config.write_text(text[:end] + "  toy:\n    embed: 64\n    latent: 32\n" + text[end:])


def test_a_fifth_model_runs_through_prediction_planning_tables_numbers_and_claims(quick_workdir, tmp_path):
    """Registered in a copy of the checkout (its module, its registry entry, its config section), a fifth model
    is trained, evaluated, probed and planned with, and appears in the tables; the paper's numbers and the claims,
    which speak of the paper's four, are the four-model run's byte for byte."""
    repo = checkout_copy(tmp_path / "checkout")
    _register_toy(repo)
    wd = tmp_path / "run"
    wd.mkdir()
    (wd / REPO_MARK).write_text(str(repo))
    snakemake(wd, "all", "--configfile", *QUICK_PROFILE)
    res = wd / "results"
    assert (res / "models" / "toy.pt").exists() and (res / "eval" / "errors" / "toy.npz").exists()
    summary = {r["model"] for r in csv.DictReader(open(res / "eval" / "prediction_summary.csv"))}
    assert summary == {*PAPER_MODELS, "toy"}
    plan = {r["method"] for r in csv.DictReader(open(res / "plan" / "summary.csv"))}
    assert "toy" in plan and len(list((res / "plan" / "toy").rglob("*.csv"))) == \
        len(list((res / "plan" / "flowmo").rglob("*.csv"))), "a learned cell per grid cell"
    assert "Toy WM" in (res / "tables" / "planning.md").read_text()
    params = {r["model"]: r for r in csv.DictReader(open(res / "tables" / "params.csv"))}
    assert params["toy"]["paper_params"] == "" and "Toy WM | " in (res / "tables" / "params.md").read_text()
    assert {r["model"] for r in csv.DictReader(open(res / "eval" / "probes.csv"))} == {*PAPER_MODELS, "toy"}
    for name in ("prediction_success", "failure_by_flow", "failure_by_strength"):
        assert (wd / "figures" / f"{name}.png").exists(), name
    ids = [r["id"] for r in csv.DictReader(open(res / "claims.csv"))]
    assert set(ids) == {c.id for c in claims()} and not [i for i in ids if "toy" in i], "the paper's claims only"
    for rel in ("results/claims.csv", "paper/generated/numbers.tex"):
        assert (wd / rel).read_bytes() == (quick_workdir / rel).read_bytes(), f"{rel}: the paper's four changed"


def test_a_rules_call_is_checked_against_its_stage_function():
    from flowmo.stages import StageError, check_call

    good = "flowmo fig-failure-by-flow --in summary={input.summary} --out pdf={output.pdf} --out png={output.png}"
    check_call("fig_failure_by_flow", good)
    with pytest.raises(StageError, match="passes summry, which flowmo.figures.failure_by_flow:build does not take"
                                         "; lacks summary"):
        check_call("fig_failure_by_flow", good.replace("--in summary=", "--in summry="))
    with pytest.raises(StageError, match="rule tab_params: its flowmo call lacks md"):
        check_call("tab_params", "flowmo tab-params --in params={input.params} --out tex={output.tex}")
    with pytest.raises(StageError, match="rule table_of_csv, tab_params: its flowmo call passes csv"):
        check_call("tab_params", "flowmo {params.call} --out tex=a --out csv=b --out md=c",
                   {"call": "tab-params --in params=x"}, rule="table_of_csv")
    check_call("claims", "flowmo claims {params.ins} --out csv=a --out md=b",
               {"ins": "--in ablation_errors=x --in probes=x --in plan_episodes=x --in params=x --in train_data=x "
                       "--in test_data=x --in flow_strength=x --in prediction_flowmo=x"})  # **runs: any other key


@pytest.mark.pipeline  # a dry run of the workflow, in a process of its own
def test_a_misspelt_key_stops_the_workflow_when_it_is_read(tmp_path):
    """A misspelt key in the figures' list stops the workflow before any job, naming the rule and the figure."""
    repo = checkout_copy(tmp_path / "checkout")
    table = repo / "src" / "flowmo" / "figures" / "__init__.py"
    table.write_text(table.read_text().replace('{"calibration": ', '{"calib": '))
    proc = _dry_run(repo, tmp_path)
    assert proc.returncode != 0
    assert "rule figure, fig_los_calibration: its flowmo call passes calib" in proc.stdout + proc.stderr


def _dry_run(repo, workdir, *args):
    return subprocess.run([sys.executable, "-m", "snakemake", "-s", str(repo / "workflow" / "Snakefile"), "-d",
                           str(workdir), "-n", "all", "--cores", "1", *args], capture_output=True, text=True,
                          env=dict(os.environ, PYTHONPATH=str(repo / "src")))


#: A figure of its own: every learned method's whole-grid success, one bar each.
TOY_FIGURE = '''"""A toy figure: each method's success over the whole grid."""

from flowmo.figures.common import read_csv, save_figure, setup_matplotlib


def build(summary, pdf, png) -> None:
    rows = [r for r in read_csv(summary, ("method", "task", "flow", "success_pct")) if r["task"] == r["flow"] == "all"]
    plt = setup_matplotlib()
    fig, ax = plt.subplots()
    ax.bar(range(len(rows)), [float(r["success_pct"]) for r in rows])
    save_figure(fig, pdf, png)
'''


@pytest.mark.pipeline  # a dry run of the workflow, in a process of its own
def test_a_figure_is_its_module_and_one_entry_of_the_figures_list(tmp_path):
    """Added to a copy of the checkout as a module and one ``FIGURES`` entry, a figure is a stage, a verb and a
    target of ``all``, its call checked and made from the entry's inputs."""
    repo = checkout_copy(tmp_path / "checkout")
    (repo / "src/flowmo/figures/toy_success.py").write_text(TOY_FIGURE)
    table = repo / "src/flowmo/figures/__init__.py"
    text = table.read_text()
    entry = 'FIGURES["toy_success"] = Output("toy figure", {"summary": SUMMARY}, "Each method\'s success.")\n'
    table.write_text(text.replace("\nTABLES = {", f"\n{entry}\nTABLES = {{"))
    proc = _dry_run(repo, tmp_path, "-p")
    assert proc.returncode == 0, proc.stderr[-2000:]
    assert "figures/toy_success.png" in proc.stdout and "wildcards: figure=toy_success" in proc.stdout
    assert "flowmo fig-toy-success --in summary=results/plan/summary.csv --out pdf=figures/toy_success.pdf" \
        in proc.stdout
