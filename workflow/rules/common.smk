# Helpers shared by all rules.

import os
import sys

from flowmo.config import sections_json, validate as flowmo_validate
from flowmo.models import MODELS

# What snakemake's validation (JSON schema) cannot check: ordered ranges, proportions.
flowmo_validate(config)

# Rules call `flowmo`; the bin folder of the Python that runs Snakemake goes
# first on PATH, so the workflow works from a virtualenv whether or not it is
# activated.
os.environ["PATH"] = os.path.dirname(sys.executable) + os.pathsep + os.environ.get("PATH", "")

SPLITS = ["train", "test"]


wildcard_constraints:
    split="|".join(SPLITS),


def config_json(*sections):
    """Canonical JSON of the config sections a job depends on, passed as a param.

    Snakemake reruns a job whose params changed, so a job reruns only when one
    of its own sections changes.
    """
    return sections_json(config, *sections)


def _one_model(model):
    """The config with only ``model``'s architecture in its models section."""
    return dict(config, models={k: v for k, v in config["models"].items() if k not in MODELS or k == model})


def train_config_json(model):
    """The sections a model's training depends on, with only that model's architecture.

    Changing another model's architecture does not rerun this model's training.
    """
    return sections_json(_one_model(model), "seed", "render", "windows", "models", "train")


def eval_config_json(model):
    """What a model's evaluation depends on: its training's sections and the eval section."""
    return sections_json(_one_model(model), "seed", "render", "windows", "models", "train", "eval")


# ---- planning grid ------------------------------------------------------------
from flowmo.names import LOS_METHODS, METHODS
from flowmo.sim import BOATS, FLOW_FAMILIES

PLAN_CELL = "{method}/{boat}/{task}/{flow}"


wildcard_constraints:
    method="|".join(METHODS),
    boat="|".join(BOATS),
    task="|".join(["reach", "station_keeping", "square", "zigzag"]),
    flow="|".join(FLOW_FAMILIES),


def plan_cells(pattern):
    """``pattern`` (with {method}, {boat}, {task}, {flow}) for every cell of the configured grid."""
    return expand(pattern, method=METHODS, boat=BOATS, task=config["plan"]["tasks"], flow=config["plan"]["flows"])


def plan_cell_json(method):
    """What one method's cells depend on (besides a learned method's trained model).

    LOS cells: the seed, the simulator and the episodes per cell. Learned cells add the renderer and the
    shared planner. The grid's task and flow lists are not part of any cell, so widening the grid adds cells
    and reruns none.
    """
    plan = config["plan"]
    if method in LOS_METHODS:
        return sections_json(dict(config, plan={"episodes": plan["episodes"]}), "seed", "sim", "plan")
    cell_plan = {k: v for k, v in plan.items() if k not in ("tasks", "flows", "overrides")}
    cell_plan["planner"] = {**plan["planner"], **plan["overrides"].get(method, {})}
    return sections_json(dict(config, plan=cell_plan), "seed", "sim", "render", "plan")


# ---- tables, figures, paper ---------------------------------------------------
FIGURE_NAMES = ["prediction_success", "failure_by_flow", "qualitative_rollouts", "experimental_setup", "architecture"]
TABLE_NAMES = ["planning", "ablation", "probes", "params"]
PACKAGE = os.path.normpath(os.path.join(workflow.basedir, "..", "src", "flowmo"))


def figure_module(name):
    """The module that draws a table or figure: an input, so editing it rebuilds that output only."""
    return os.path.join(PACKAGE, "figures", f"{name}.py")


def qualitative_inputs(wildcards=None):
    """{boat/task: the FlowMo-WM cell trajectories} for the qualitative figure's rows."""
    from flowmo.figures.qualitative_rollouts import row_flows

    flows = row_flows(config["plan"]["tasks"], config["plan"]["flows"])
    return {
        f"{b}/{t}": f"results/plan/flowmo/{b}/{t}/{flows[t]}.trajectories.npz"
        for b in BOATS
        for t in config["plan"]["tasks"]
    }


def in_args(inputs: dict) -> str:
    return " ".join(f"--in {k}={v}" for k, v in inputs.items())


# The conda environment of every rule, for users on conda (`--sw-deployment-method conda`); generated from
# environment.lock by `flowmo conda-env` (a test keeps it in step).
CONDA_ENV = "../envs/flowmo.yaml"
