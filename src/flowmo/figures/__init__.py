"""The paper's tables and figures (matplotlib); nothing here feeds a model.

``FIGURES`` and ``TABLES`` are the one list of them. A figure ``<name>`` is drawn by ``build`` of
``flowmo.figures.<name>`` into ``figures/<name>.{pdf,png}``; a table by ``build`` of
``flowmo.figures.<name>_table`` into ``results/tables/<name>.{tex,csv,md}``. Each entry says what its
``build`` reads and what the report says of it; the stage table (``flowmo.stages.STAGES``, stages
``fig_<name>`` and ``tab_<name>``), the workflow's ``figure`` and ``table`` rules and ``rule all`` follow
from here. Cheap to import: no matplotlib, no numpy.
"""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class Output:
    """One table or figure: ``build``'s inputs, the run config it reads, and its caption in the report."""

    help: str
    #: {``build``'s keyword: results file}, or the name of a function of the run config in the output's own
    #: module that returns them (the qualitative figure's cells depend on the configured grid).
    inputs: dict | str
    caption: str
    #: Config paths its ``build`` reads as ``cfg`` (``flowmo.stages.Stage.sections``).
    sections: tuple = ()
    #: Identities fixed by the output itself (the architecture figure is FlowMo-WM's).
    fixed: tuple = ()
    #: Whether it runs torch (its threads follow the rule's ``threads``).
    torch: bool = False
    #: A table's formats; the parameter table has no CSV of its own (its CSV, which ``count_params`` writes,
    #: is its input).
    formats: tuple = ("tex", "csv", "md")


SUMMARY = "results/plan/summary.csv"
LADDER = "results/plan/ladder.csv"

FIGURES = {
    "prediction_success": Output(
        "prediction and success figure",
        {"prediction": "results/eval/prediction.csv", "summary": SUMMARY},
        "(A) Open-loop position error over the rollout horizon with 95 % bootstrap intervals; (B, C) planning "
        "success per task for the twin-thruster and the triangular boat, learned planners only, averaged over the "
        "flow families."),
    "failure_by_flow": Output(
        "failure-by-flow heatmaps", {"summary": SUMMARY},
        "Failure rate (100 % minus success) per method and flow family over the four tasks, twin-thruster boat "
        "left, triangular boat right; learned planners above the divider, LOS references below."),
    "los_calibration": Output(
        "supplementary figure: the LOS references against the paper's",
        {"calibration": "results/plan/los_calibration.csv"},
        "Supplementary figure (the paper has none like it): the four LOS references on both boats against the "
        "paper's LOS block of Table 1, with 95 % Wilson intervals, and the twin's success against flow strength "
        "(peak flow speed over the boat's still-water top speed). Drawn from the grid's LOS cells "
        "(``results/plan/los_calibration.csv``); the calibration behind it is ``paper/PROTOCOL.md`` section 15."),
    "failure_by_strength": Output(
        "supplementary figure: every method's failure against flow strength",
        {"table": "results/plan/failure_by_strength.csv"},
        "Supplementary figure (the paper has none like it): every method's failure % against flow strength, the "
        "flow's peak speed over the boat's still-water top speed, in the LOS calibration's bins, with 95 % Wilson "
        "intervals (``results/plan/failure_by_strength.csv``), and the planner's ceiling over the true simulator "
        "(dotted: perfect prediction). It backs the claims check's row for the "
        "Discussion's \"when the ambient flow magnitude exceeds the vehicle's effective control authority, "
        "planning can fail\"."),
    "ood_strength": Output(
        "supplementary figure: every model's pos@60 in and out of the training distribution",
        {"bins": "results/eval/ood_bins.csv"},
        "Supplementary figure (the paper has none like it): every model's position error at h = 60 against the "
        "mean flow speed (left) and the mean spatial flow gradient (right) at the boat's true positions over the "
        "window's horizon, the test split solid and each split outside the training distribution (ood.splits: "
        "faster flows, sharper flows) continuing it, with 95 % bootstrap intervals over episodes "
        "(``results/eval/ood_bins.csv``). It backs the claims report's reported rows for the Discussion's \"the "
        "inferred context may extrapolate poorly\" (``paper/PROTOCOL.md`` section 23)."),
    "ladder": Output(
        "supplementary figure: the planner's ladder, and where each learned planner sits on it",
        {"ladder": LADDER},
        "Supplementary figure (the paper has none like it): planning success against the differential error at "
        "h = 20 (top: one minus the share of the true differences between candidates that the planner's model "
        "predicts) and against the ranking error (bottom: one minus the rank correlation of its route costs with "
        "the true ones), for the shared planner over the true simulator (the ceiling, at 0), degraded one way at a "
        "time (the ladder: a common pose or velocity error, the flow hidden, each candidate's own velocity error "
        "at three sizes) and over each learned world model, measured on its own planning cells' states, with 95 % "
        "Wilson and bootstrap intervals (``results/plan/ladder.csv``; ``paper/PROTOCOL.md`` section 25)."),
    "qualitative_rollouts": Output(
        "qualitative rollouts figure", "row_inputs",
        "Representative FlowMo-WM planning executions: one row per task, each with its own flow family; first, "
        "middle and final frames for each boat with trajectory, goals and flow arrows drawn as overlays (never "
        "model input).",
        sections=("seed", "sim", "plan.flows")),
    "experimental_setup": Output(
        "experimental-setup figure", {},
        "The two morphologies with their thrusters, one route of each planning task, and representative flow "
        "families (speed as shading, direction as arrows).",
        sections=("seed", "sim")),
    "architecture": Output(
        "architecture figure", {},
        "FlowMo-WM's architecture drawn from the model definition: shared encoder, short branch (z_t), long "
        "strided branch (c_t), the zero-context residual transition and the pose head, with sizes and parameter "
        "counts.",
        sections=("models.encoder_channels", "models.head_hidden", "models.{model}"), fixed=(("model", "flowmo"),),
        torch=True),
}

TABLES = {
    "planning": Output(
        "the planning table (Table 1)", {"summary": SUMMARY},
        "Aggregate downstream planning results split by boat morphology (paper: Table \"planning summary\"). "
        "Success is the percentage of episodes that reach the active terminal goal within 0.65 m; final distance "
        "is averaged over all episodes, energy (sum of squared thruster commands) and steps over successful "
        "episodes. Learned visual world-model planners above, LOS references below; bold marks the best entry of "
        "each block and column."),
    "ablation": Output(
        "the context-ablation table", {"ablation": "results/eval/ablation.csv"},
        "Prediction-time context ablation of FlowMo-WM: position error (m) at rollout steps 20 and 60 with the "
        "inferred context, the context set to zero, and the context of another window (shuffled), with 95 % "
        "bootstrap intervals over test episodes."),
    "probes": Output(
        "the probe table", {"probes": "results/eval/probes.csv"},
        "Frozen linear (ridge) probes: held-out R^2 from each model's latent (FlowMo-WM: z, c and [z, c]) to the "
        "boat's momentum, the local flow at the boat and the episode's drift summary."),
    "ceiling": Output(
        "supplementary table: the planner's ceiling beside the learned planners",
        {"ceiling": "results/plan/ceiling_summary.csv", "summary": SUMMARY},
        "Supplementary table (the paper has none like it): success % per boat and task, with 95 % Wilson intervals "
        "and counts, of the shared planner over the true simulator (perfect prediction: the planner's ceiling, a "
        "diagnostic, not one of the paper's methods) beside each learned planner over its world model, on the same "
        "paired episodes (the ceiling on the first ``plan.ceiling.episodes`` of each cell). A low ceiling means "
        "the planner limits the task; a high ceiling over a low learned planner, the model."),
    "ladder": Output(
        "supplementary table: the planner's ladder beside the learned planners",
        {"ladder": LADDER},
        "Supplementary table (the paper has none like it): per boat, planning success (95 % Wilson, counts) and "
        "the differential response at h = 20 (gain, explained share, Spearman rank correlation of the route "
        "costs, with 95 % bootstrap intervals over episodes) of the shared planner over the true simulator, "
        "over that simulator degraded one way at a time, and over each learned world model. A learned planner "
        "that sits on the curve of the candidates' own errors loses the task through its differences between "
        "commands, not through its common error."),
    "params": Output(
        "the parameter-count table", {"params": "results/tables/params.csv"},
        "Parameter counts of the world models against the paper's.", formats=("tex", "md")),
}


def module(kind: str, name: str) -> str:
    """The module that builds figure (``kind`` "fig") or table ("tab") ``name``."""
    return f"flowmo.figures.{name}" if kind == "fig" else f"flowmo.figures.{name}_table"


def entries() -> dict:
    """{stage name (``fig_<name>``, ``tab_<name>``): its ``Output``}, figures first."""
    return {**{f"fig_{n}": o for n, o in FIGURES.items()}, **{f"tab_{n}": o for n, o in TABLES.items()}}


def inputs_of(stage: str, cfg: dict) -> dict:
    """{``build``'s keyword: file} of a table's or figure's stage under the run config ``cfg``."""
    out = entries()[stage]
    if isinstance(out.inputs, dict):
        return dict(out.inputs)
    from importlib import import_module

    kind, name = stage.split("_", 1)
    return getattr(import_module(module(kind, name)), out.inputs)(cfg)
