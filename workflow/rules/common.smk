# Shared by all rules: the validated run config, the grid's wildcards and each job's parameters.

import os
import sys

from flowmo.figures import FIGURES, TABLES
from flowmo.figures import entries as output_entries, inputs_of as output_files
from flowmo.config import RUN_CONFIG_VARIABLE, validate as validate_config, write_run_config
from flowmo.device import REQUIRE_CUDA_VARIABLE
from flowmo.names import (
    BOATS,
    DIAGNOSTICS,
    FLOW_FAMILIES,
    LADDER_RUNGS,
    LOS_METHODS,
    METHODS,
    MODELS,
    SEED_DIR_PATTERN,
    SPLITS,
    TASKS,
)
from flowmo.names import seed_dir, seed_of
from flowmo.stages import STAGES, job_config, module_files

# The config is validated once, here (the schema and what it cannot say), and written as this run's config
# file, named by its content's hash; every job's `flowmo` verb reads it from the path in $FLOWMO_RUN_CONFIG.
validate_config(config)
os.environ[RUN_CONFIG_VARIABLE] = str(write_run_config(config, os.path.join(".snakemake", "flowmo")))

# Rules call `flowmo`; the bin folder of the Python that runs Snakemake goes first on PATH, so the
# workflow works from a virtualenv whether or not it is activated.
os.environ["PATH"] = os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", "")

# A run given GPUs as a resource (`--resources gpu=N`, as profiles/gpu gives) means its torch jobs for them: each
# such job then stops at its start, naming the fix, where torch sees no CUDA device, rather than run a paper-size
# training on the CPU for days. FLOWMO_REQUIRE_CUDA=0 in the environment runs them on the CPU anyway.
_gpus = workflow.global_resources.get("gpu")
_gpus = getattr(_gpus, "value", _gpus)  # Snakemake 9 holds a Resource, earlier ones the number
os.environ.setdefault(REQUIRE_CUDA_VARIABLE, "1" if isinstance(_gpus, (int, float)) and _gpus > 0 else "0")


# The splits outside the training distribution (ood.splits): each generated and evaluated, never trained on.
OOD_SPLITS = list(config["ood"]["splits"])


wildcard_constraints:
    split="|".join(SPLITS),
    ood="|".join(OOD_SPLITS),
    model="|".join(MODELS),
    method="|".join(METHODS + DIAGNOSTICS),
    boat="|".join(BOATS),
    task="|".join(TASKS),
    flow="|".join(FLOW_FAMILIES),
    seed_dir=SEED_DIR_PATTERN,


# ---- training seeds -------------------------------------------------------------
# Each training seed of train.seeds has its own models, evaluation and learned planning cells: seed 0's under
# results/, seed s's under results/seeds/s/ (the {seed_dir} wildcard), in the same layout below it.
SEED_DIRS = [seed_dir(s) for s in config["train"]["seeds"]]
EXTRA_SEEDS = [s for s in config["train"]["seeds"] if s != 0]


def train_seed(wildcards):
    """The training seed of a job's {seed_dir}."""
    return seed_of(wildcards.seed_dir)


def job(stage):
    """A rule's `params`: the config its job reads (`flowmo.stages.job_config`), for its wildcards.

    Snakemake reruns a job whose params changed, so a job reruns exactly when a value it reads changes.
    """
    return lambda wildcards: job_config(config, stage, **dict(wildcards.items()))


# ---- planning grid ------------------------------------------------------------
PLAN_CELL = "{method}/{boat}/{task}/{flow}"


def plan_cells(pattern, methods=METHODS):
    """``pattern`` (with {method}, {boat}, {task}, {flow}) for every cell of the configured grid (of ``methods``)."""
    return expand(pattern, method=methods, boat=BOATS, task=config["plan"]["tasks"], flow=config["plan"]["flows"])


def seed_cells(wildcards):
    """The grid's cells as a training seed meets them: its own learned cells, the one run of the LOS cells."""
    return plan_cells(f"{wildcards.seed_dir}/plan/{PLAN_CELL}.csv", MODELS) + plan_cells(
        f"results/plan/{PLAN_CELL}.csv", LOS_METHODS
    )


def seed_claim_inputs(root):
    """The files of one training seed's run that the claims read: its prediction errors and its planning episodes."""
    return {
        **{f"prediction_{m}": f"{root}/eval/errors/{m}.npz" for m in MODELS},
        "ablation_errors": f"{root}/eval/errors/ablation.npz",
        "plan_episodes": f"{root}/plan/episodes.csv",
    }


# ---- tables, figures, paper ---------------------------------------------------
# The figure and table rules take each one's inputs, call and caption from their one list (flowmo.figures).
FIGURE_NAMES, TABLE_NAMES = list(FIGURES), list(TABLES)
TABLES_WITH_CSV = [name for name, table in TABLES.items() if "csv" in table.formats]


def here(path) -> str:
    """``path`` relative to the run's folder (the working directory), so that a finished run moved or copied
    elsewhere with its checkout names the same inputs and params, and reruns nothing."""
    return os.path.relpath(path)


def figure_module(stage):
    """The code that makes a table, a figure, the paper's numbers or the claims: an input, so editing it rebuilds
    exactly the outputs whose code it is. The files of the stage's module and of every project module it imports,
    found from the code (flowmo.stages.module_files)."""
    return [here(path) for path in module_files(STAGES[stage].function.split(":")[0])]


def in_args(inputs: dict) -> str:
    return " ".join(f"--in {k}={v}" for k, v in inputs.items())


def output_call(stage, threads=1):
    """A table's or figure's flowmo call less its outputs: the verb, its inputs, and its torch threads."""
    torch = f" --threads {threads}" if STAGES[stage].torch else ""
    return " ".join(part for part in (stage.replace("_", "-"), in_args(output_files(stage, config))) if part) + torch


def output_rule(stage):
    """Which of the figure, table and table_of_csv rules (the last for a table whose CSV is its input) makes a
    table's or figure's stage."""
    if stage.startswith("fig_"):
        return "figure"
    return "table" if stage[4:] in TABLES_WITH_CSV else "table_of_csv"


def output_stage(kind, wildcards):
    """The stage of a figure ("fig") or table ("tab") rule's job: fig_<figure> or tab_<table>."""
    return f"{kind}_{wildcards.figure if kind == 'fig' else wildcards.table}"


def output_inputs(kind):
    return lambda wildcards: output_files(output_stage(kind, wildcards), config)


def output_module(kind):
    return lambda wildcards: figure_module(output_stage(kind, wildcards))


def output_params(kind):
    """A figure or table rule's params: its call, its report caption, and the config it reads."""
    return dict(
        call=lambda wildcards, threads: output_call(output_stage(kind, wildcards), threads),
        caption=lambda wildcards: output_entries()[output_stage(kind, wildcards)].caption,
        cfg=lambda wildcards: job_config(config, output_stage(kind, wildcards)),
    )


# The conda environment of every rule, for users on conda (`--sw-deployment-method conda`); generated from
# environment.lock by `flowmo conda-env` (a test keeps it in step).
CONDA_ENV = "../envs/flowmo.yaml"
