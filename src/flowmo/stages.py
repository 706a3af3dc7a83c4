"""The workflow's stages: for each one, the library function that runs it and the config it depends on.

This table is the one place that says which configuration a stage reads. The workflow's rules build their
``params`` from it (``job_config``), so a job reruns exactly when a value it reads changes; the ``flowmo``
command reads the same table to hand each library function the same values. Stage names are the rules'
names; the command's verb is the name with dashes (``plan_cell_learned`` -> ``flowmo plan-cell-learned``).

A stage's ``sections`` are config paths: ``"seed"`` is a whole top-level section, ``"plan.episodes"`` one key
of it, and ``{model}`` or ``{method}`` stand for the job's identity (its wildcards). ``job_config`` keeps
exactly these paths, so one model's training sees only its own architecture and a LOS cell sees neither the
renderer nor the planner. Cheap to import: no torch, no numpy.
"""

from __future__ import annotations

import ast
import copy
import functools
import re
from dataclasses import dataclass
from pathlib import Path

from flowmo.errors import FlowmoError
from flowmo.figures import FIGURES
from flowmo.figures import entries as figure_entries
from flowmo.figures import module as figure_module
from flowmo.names import BOATS, DIAGNOSTICS, FLOW_FAMILIES, LADDER_RUNGS, METHODS, MODELS, SPLITS, TASKS

#: The choices of each identity a stage can take (its wildcards). ``train_seed`` is one of ``train.seeds``: any
#: non-negative integer, 0 where not given. ``ood`` is a name of ``ood.splits`` (``str``: any such name).
IDENTITIES = {"split": SPLITS, "model": MODELS, "method": METHODS + DIAGNOSTICS, "boat": BOATS, "task": TASKS,
              "flow": FLOW_FAMILIES, "train_seed": None, "ood": str, "rung": LADDER_RUNGS}
#: An ``ood.splits`` name (the config schema's pattern).
OOD_NAME = re.compile(r"[a-z][a-z0-9_]*")
#: Config paths that say which jobs a run has, not what any job computes: no job's config holds them, so adding a
#: training seed reruns nothing of the others.
RUN_KEYS = ("train.seeds",)
#: Config paths that say where a job's inputs come from, not what it computes from them: no job's config holds
#: them (a model installed from a reference is the same bytes as the one trained), and the training rule takes
#: ``train.from`` as a parameter of its own where it is set.
SOURCE_KEYS = ("train.from",)

#: The trainings in the order they take the cores, the longest first: the run's critical path is its longest
#: training, and two of the four run at a time, so that one must start at once (at 4c182ad, with one priority for
#: all four, Snakemake started PlaNet/RSSM's 64-minute training third, 21 minutes after the data, on a 2-core
#: 2.45 GHz EPYC). The order of ``reference/default/jobs.csv``'s training times (tests/test_time_split.py).
TRAINING_ORDER = ("rssm", "flowmo", "tdmpc2", "lewm")


def training_priority(model: str) -> int:
    """The training rule's priority for ``model``: above every other rule's (0), the longest training highest; a
    model not in ``TRAINING_ORDER`` (one a user adds) after those."""
    return 10 + (len(TRAINING_ORDER) - TRAINING_ORDER.index(model) if model in TRAINING_ORDER else 0)


ARCHITECTURE = FIGURES["architecture"].sections
TRAINING = ("seed", "render", "windows", *ARCHITECTURE, "train")
EVALUATION = (*TRAINING, "eval")


@dataclass(frozen=True)
class Stage:
    """One stage: ``function`` ("module:name") called with its job config as ``cfg`` (if it has
    ``sections``), its identities, and its inputs and outputs as keyword arguments."""

    function: str
    help: str
    sections: tuple = ()
    ids: tuple = ()
    #: Identities fixed by the stage itself (the ablation is FlowMo-WM's).
    fixed: tuple = ()
    #: Whether it runs torch (its threads follow the rule's ``threads``).
    torch: bool = False
    #: Whether it runs torch on the accelerator where there is one (``train.device``, ``plan.device``): its
    #: rule declares ``resources: gpu=1``, so a profile that gives ``--resources gpu=N`` runs at most N of these
    #: jobs at once, and each such job takes a GPU of its own (``flowmo.device.claim_gpu``).
    device: bool = False


STAGES = {
    "generate_dataset": Stage("flowmo.data:generate_dataset", "simulate one split's episodes into a dataset",
                              ("seed", "sim", "data"), ids=("split",), torch=True),
    "generate_ood_dataset": Stage("flowmo.data:generate_ood_dataset", "simulate one split outside the training "
                                  "distribution (ood.splits) into a dataset",
                                  ("seed", "sim", "data", "ood.splits.{ood}"), ids=("ood",), torch=True),
    "train": Stage("flowmo.train:train", "train one world model on the training split (one training seed)",
                   TRAINING, ("model", "train_seed"), torch=True, device=True),
    "install_model": Stage("flowmo.train:install_model", "install one model from a reference (train.from) in "
                           "place of training it, checked against its recorded sha256 and this profile",
                           TRAINING, ("model", "train_seed"), torch=True),
    "count_params": Stage("flowmo.models:write_param_table", "every model's parameter count against the "
                          "paper's", ("models",), torch=True),
    "evaluate": Stage("flowmo.evaluate:evaluate_model", "open-loop prediction metrics of one model",
                      EVALUATION, ("model",), torch=True, device=True),
    "evaluate_ood": Stage("flowmo.ood:evaluate_ood", "every model's open-loop error on one split outside the "
                          "training distribution, and FlowMo-WM's context ablation there",
                          ("seed", "render", "windows", "models", "train", "eval", "ood.splits.{ood}"), ("ood",),
                          torch=True, device=True),
    "summarize_ood": Stage("flowmo.ood:summarize_ood", "the splits outside the training distribution against the "
                           "test split, and pos@60 by the windows' flow speed and gradient",
                           ("seed", "windows", "eval", "ood")),
    "gather_prediction": Stage("flowmo.evaluate:gather_prediction", "all models' prediction CSVs in one"),
    "ablation": Stage("flowmo.evaluate:ablation", "FlowMo-WM with inferred, zero and shuffled context",
                      EVALUATION, fixed=(("model", "flowmo"),), torch=True, device=True),
    "probes": Stage("flowmo.probes:run_probes", "frozen linear probes of every model's latents",
                    ("seed", "render", "windows", "models", "train", "eval"), torch=True, device=True),
    "plan_cell_los": Stage("flowmo.plan.cell:write_cell", "one LOS cell of the planning grid",
                           ("seed", "sim", "plan.episodes", "plan.los"), ("method", "boat", "task", "flow")),
    "plan_cell_learned": Stage("flowmo.plan.cell:write_cell", "one learned cell of the planning grid",
                               ("seed", "sim", "render", "plan.episodes", "plan.device", "plan.rollout",
                                "plan.planner"),
                               ("method", "boat", "task", "flow"), torch=True, device=True),
    "plan_cells_learned": Stage("flowmo.plan.cell:write_learned_cells", "a learned method's cells of one boat and "
                                "task, of every family of plan.flows, planned together (plan.group_flows)",
                                ("seed", "sim", "render", "plan.episodes", "plan.flows", "plan.device",
                                 "plan.rollout", "plan.planner"), ("method", "boat", "task"), torch=True,
                                device=True),
    "plan_cell_ceiling": Stage("flowmo.plan.cell:write_cell", "one cell of the planner's ceiling: the shared "
                               "planner over the true simulator (a diagnostic, not one of the paper's methods)",
                               ("seed", "sim", "plan.episodes", "plan.ceiling", "plan.planner"),
                               ("method", "boat", "task", "flow")),
    "plan_ladder_rung": Stage("flowmo.plan.ladder:write_rung", "one rung of the planner's ladder for one boat: the "
                              "shared planner over the true simulator degraded one way (a diagnostic)",
                              ("seed", "sim", "plan.episodes", "plan.tasks", "plan.flows", "plan.ladder",
                               "plan.planner"), ("rung", "boat")),
    "ladder_response": Stage("flowmo.plan.ladder:replay_response", "one learned model's differential response on "
                             "its learned cells' states of one boat (the planner's ladder)",
                             ("seed", "sim", "render", "plan.episodes", "plan.tasks", "plan.flows", "plan.ladder",
                              "plan.planner"), ("method", "boat"), torch=True),
    "summarize_ladder": Stage("flowmo.plan.ladder:summarize_ladder", "the planner's ladder and every learned model's "
                              "differential response into its table", ("seed", "eval.bootstrap", "plan.ladder",
                                                                       "plan.planner")),
    "summarize_plan": Stage("flowmo.plan.cell:summarize", "the planning cells' CSVs into the grid's summary"),
    "los_calibration": Stage("flowmo.plan.calibration:write_los_calibration",
                             "the grid's LOS cells against the paper's LOS block, by task, family and flow strength",
                             ("seed", "sim", "plan.episodes")),
    "summarize_ceiling": Stage("flowmo.plan.cell:summarize", "the planner's ceiling's cells into its summary"),
    "failure_by_strength": Stage("flowmo.plan.calibration:write_failure_by_strength",
                                 "every method's failure against flow strength relative to the boat's authority",
                                 ("seed", "sim", "plan.episodes")),
    # every table and figure of the paper, from their one list (flowmo.figures)
    **{stage: Stage(f"{figure_module(*stage.split('_', 1))}:build", out.help, out.sections, fixed=out.fixed,
                    torch=out.torch) for stage, out in figure_entries().items()},
    "paper_numbers": Stage("flowmo.paper.numbers:write_numbers",
                           "every number and directional phrase of the paper as a macro",
                           ("seed", "sim", "data", "render", "windows", "models", "train", "eval", "plan")),
    "claims": Stage("flowmo.claims.report:write_claims", "judge each of the paper's claims: verdict and interval",
                    ("seed", "sim", "data", "render", "windows", "models", "train", "eval", "plan")),
    # run by the claims rule before the claims check (claims.md opens with it), beside results/claims.csv
    "manifest": Stage("flowmo.manifest:write_manifest", "the run manifest: commit, profile and config "
                      "fingerprint, machine, versions, the models' training devices"),
    "summary": Stage("flowmo.summary:write_summary", "the run's results page: its headline numbers beside the "
                     "paper's, what it reproduces and how far it is from the paper"),
    "paper": Stage("flowmo.paper.build:build_paper", "the paper's PDF with latexmk"),
    "conda_env": Stage("flowmo.condaenv:write_conda_env", "the rules' conda environment from environment.lock"),
    "inspect_dataset": Stage("flowmo.data:describe_dataset", "verify a dataset against its manifest"),
}


class StageError(FlowmoError, ValueError):
    """A job identity that the stage does not know."""


def identities(stage: str, given: dict) -> dict:
    """The job's identities: ``given`` (checked against their choices) plus the stage's fixed ones."""
    st = STAGES[stage]
    ids = dict(st.fixed)
    for key in st.ids:
        value = given.get(key)
        if key == "train_seed":
            value = 0 if value is None else value
            if isinstance(value, bool) or not isinstance(value, int) or value < 0:
                raise StageError(f"{stage}: train_seed {value!r} is not a non-negative integer")
        elif IDENTITIES[key] is str:
            if not isinstance(value, str) or not OOD_NAME.fullmatch(value):
                raise StageError(f"{stage}: {key} {value!r} is not a split name of ood.splits")
        elif value not in IDENTITIES[key]:
            raise StageError(f"{stage}: {key} {value!r} is not one of {IDENTITIES[key]}")
        ids[key] = value
    return ids


def planner_for(cfg: dict, method: str) -> dict:
    """The shared planner's settings for ``method``: ``plan.planner`` with ``plan.overrides[method]`` over it.

    The one place where a method's planner overrides are merged.
    """
    return {**cfg["plan"]["planner"], **cfg["plan"]["overrides"].get(method, {})}


def job_config(cfg: dict, stage: str, **given) -> dict:
    """The config one job of ``stage`` depends on: exactly the stage's paths, for the job's identities.

    Keys are sorted, so equal configs give equal parameters. A learned cell's ``plan.planner`` is the
    method's own (``planner_for``).
    """
    st = STAGES[stage]
    ids = identities(stage, given)
    out: dict = {}
    for path in st.sections:
        keys = path.format(**ids).split(".")
        node, dst = cfg, out
        try:
            for k in keys[:-1]:
                node = node[k]
                dst = dst.setdefault(k, {})
            dst[keys[-1]] = planner_for(cfg, ids["method"]) if keys == ["plan", "planner"] and "method" in ids else \
                copy.deepcopy(node[keys[-1]])  # a copy: the keys dropped below stay in the caller's config
        except KeyError:
            raise StageError(f"{stage}: the config has no {'.'.join(keys)} (for its job "
                             f"{', '.join(f'{k} {v}' for k, v in ids.items())})") from None
    for path in (*RUN_KEYS, *SOURCE_KEYS):
        *parents, last = path.split(".")
        node = out
        for k in parents:
            node = node.get(k, {})
        node.pop(last, None)
    return _sorted(out)


def _sorted(node):
    if isinstance(node, dict):
        return {k: _sorted(node[k]) for k in sorted(node)}
    if isinstance(node, list):
        return [_sorted(v) for v in node]
    return node


def _signature(stage: str) -> ast.arguments:
    """The arguments of the stage's library function, read from its module's source (nothing imported: the
    workflow checks every rule at start-up)."""
    module, name = STAGES[stage].function.split(":")
    path = Path(__file__).parent.joinpath(*module.split(".")[1:])
    path = path / "__init__.py" if path.is_dir() else path.with_suffix(".py")
    for node in ast.walk(ast.parse(path.read_text())):
        if isinstance(node, ast.FunctionDef) and node.name == name:
            return node.args
    raise StageError(f"{stage}: {path} has no function {name}")


def check_call(stage: str, shell: str, params: dict | None = None, rule: str | None = None) -> None:
    """A rule's ``flowmo`` call against its stage's function, when the workflow is read rather than when the job
    runs: every ``--in KEY=`` and ``--out KEY=`` of the command (``{params.name}`` expanded from ``params``'
    strings) is one of the function's parameters, and every parameter without a default that is not the config,
    the log, a job identity or a list of bare paths is given. Raises a ``StageError`` naming the rule (``rule``,
    where it is not the stage's own: the figure and table rules) and the keys."""
    st = STAGES[stage]
    for name, value in (params or {}).items():
        if isinstance(value, str):
            shell = shell.replace(f"{{params.{name}}}", value)
    given = set(re.findall(r"--(?:in|out) ([A-Za-z_][A-Za-z0-9_/]*)=", shell))
    args = _signature(stage)
    positional = args.posonlyargs + args.args
    defaults = [None] * (len(positional) - len(args.defaults)) + list(args.defaults)
    named = {a.arg for a in positional + args.kwonlyargs}
    required = {a.arg for a, d in zip(positional, defaults) if d is None} | {
        a.arg for a, d in zip(args.kwonlyargs, args.kw_defaults) if d is None}
    required -= {"cfg", "log", *st.ids, *(k for k, _ in st.fixed)}
    if args.vararg is not None:  # bare paths fill the leading positional parameters
        required -= {a.arg for a in positional}
    unknown = sorted(given - named) if args.kwarg is None else []
    missing = sorted(required - given)
    if unknown or missing:
        raise StageError(f"rule {stage if rule is None else f'{rule}, {stage}'}: its flowmo call " + "; ".join(
            part for part in (f"passes {', '.join(unknown)}, which {st.function} does not take" if unknown else "",
                              f"lacks {', '.join(missing)}" if missing else "") if part))


#: The package's folder: where ``module_files`` finds a module's file.
PACKAGE = Path(__file__).resolve().parent


def _module_path(name: str) -> Path | None:
    """The file of project module ``name`` (``flowmo...``): its ``.py``, or its package's ``__init__.py``."""
    parts = name.split(".")
    if parts[0] != "flowmo":
        return None
    base = PACKAGE.joinpath(*parts[1:])
    for path in (base.with_suffix(".py"), base / "__init__.py"):
        if path.is_file():
            return path
    return None


@functools.cache
def _imported(path: Path, name: str) -> frozenset[str]:
    """The project modules that module ``name`` (at ``path``) names in an import, anywhere in its code (a function's
    own imports included), with each one's parent packages (importing ``a.b.c`` runs ``a`` and ``a.b`` first).
    Parsed once per file and process: the workflow asks for it for every table, figure and report job."""
    package = name if path.name == "__init__.py" else name.rsplit(".", 1)[0]
    out = set()
    for node in ast.walk(ast.parse(path.read_text(), str(path))):
        if isinstance(node, ast.Import):
            names = [alias.name for alias in node.names]
        elif isinstance(node, ast.ImportFrom):
            base = node.module or ""
            if node.level:
                up = package.split(".")
                base = ".".join(up[:len(up) - node.level + 1] + ([base] if base else []))
            names = [base] + [f"{base}.{alias.name}" for alias in node.names]  # ``from a import b``: a, or a.b
        else:
            continue
        for full in names:
            parts = full.split(".")
            out |= {".".join(parts[:k]) for k in range(1, len(parts) + 1)}
    return frozenset(m for m in out if _module_path(m) is not None)


def module_files(module: str) -> list[Path]:
    """The files of project module ``module`` and of every project module it imports, directly or through others,
    found from the code: what a job running ``module`` executes of the package, so that a rule depending on these
    files reruns exactly when code it runs changes."""
    seen, todo = set(), [module]
    parts = module.split(".")
    todo += [".".join(parts[:k]) for k in range(1, len(parts))]  # its parent packages run first
    while todo:
        name = todo.pop()
        if name in seen or _module_path(name) is None:
            continue
        seen.add(name)
        todo += sorted(_imported(_module_path(name), name) - seen)
    return sorted(_module_path(name) for name in seen)

