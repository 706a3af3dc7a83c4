"""The paper's named things, each defined once, in the paper's order (no torch, no numpy: cheap to import).

Boats, tasks, flow families, the dataset splits, the world models and the planning methods, with the labels
that tables and figures print. ``flowmo.sim`` builds the boats and flows named here, ``flowmo.plan`` the tasks
and methods, ``flowmo.models`` the models; the workflow's wildcards come from here.

A world model is its module plus one ``MODEL_REGISTRY`` entry (and its ``models.<name>`` config section): the
entry names its class, label, colour and macro name, and, for the paper's four, the paper's parameter count.
``MODELS`` is every registered model (what a run trains, evaluates and plans with); ``PAPER_MODELS`` the
paper's comparison set, which the paper's numbers and the claims check speak of.
"""

from dataclasses import dataclass


@dataclass(frozen=True)
class Method:
    """One planning method: its label, colour and the letters-only name its macros take in numbers.tex."""

    label: str
    colour: str
    macro: str


@dataclass(frozen=True)
class Model(Method):
    """One world model: ``cls`` ("module:Class") builds it from its ``models.<name>`` config section;
    ``paper_params``: the paper's parameter count, None for a model that is not one of the paper's."""

    cls: str = ""
    paper_params: int | None = None

#: The two boat morphologies (``flowmo.sim.vehicles``).
BOATS = ("twin", "triangle")
#: The ten hidden flow families (``flowmo.sim.flows``).
FLOW_FAMILIES = (
    "none",
    "uniform",
    "vortex",
    "double_gyre",
    "source_sink",
    "source_sink_pair",
    "gradient",
    "shear",
    "turbulent_patch",
    "random_fourier",
)
#: The four planning tasks (``flowmo.plan.tasks``).
TASKS = ("reach", "station_keeping", "square", "zigzag")
#: The dataset splits.
SPLITS = ("train", "test")
#: The validation split: drawn like the test split under its own seeds, for choosing a recipe (never
#: trained on, never reported; ``studies/recipe/select_recipe.py``, paper/PROTOCOL.md section 18).
VALIDATION = "validation"
#: Frames of history a window carries: o_{t-31..t} (the paper's 32).
HISTORY = 32
#: The context-ablation conditions of FlowMo-WM's c_t (the paper's inferred, zero and shuffled context).
CONTEXTS = ("inferred", "zero", "shuffled")

#: The world models: FlowMo-WM and the three parameter-matched comparison models, in the paper's order.
MODEL_REGISTRY = {
    "flowmo": Model("FlowMo-WM", "#d62728", "Flowmo", "flowmo.models.flowmo:FlowMoWM", 663_964),
    "lewm": Model("LeWorldModel", "#1f77b4", "Lewm", "flowmo.models.lewm:LeWM", 664_612),
    "rssm": Model("PlaNet/RSSM", "#2ca02c", "Rssm", "flowmo.models.rssm:RSSM", 664_644),
    "tdmpc2": Model("TD-MPC2", "#9467bd", "Tdmpc", "flowmo.models.tdmpc2:TDMPC2", 667_780),
}
#: The four LOS reference controllers (``flowmo.plan.los``).
LOS_REGISTRY = {
    "pid_los": Method("PID/LOS", "#7f7f7f", "PidLos"),
    "noflow_los": Method("No-Flow LOS", "#bcbd22", "NoflowLos"),
    "estimator_los": Method("Current-Estimator LOS", "#17becf", "EstimatorLos"),
    "oracle_los": Method("Oracle-Flow LOS", "#8c564b", "OracleLos"),
}
#: Every registered world model: what a run trains, evaluates and plans with.
MODELS = tuple(MODEL_REGISTRY)
#: The paper's comparison set (FlowMo-WM first): the models the paper's numbers and claims speak of.
PAPER_MODELS = tuple(m for m, e in MODEL_REGISTRY.items() if e.paper_params is not None)
LOS_METHODS = tuple(LOS_REGISTRY)
#: The planning grid's methods: the learned planners above, the LOS references below (the paper's table order).
METHODS = MODELS + LOS_METHODS
#: The paper's planning methods (Table 1).
PAPER_METHODS = PAPER_MODELS + LOS_METHODS
#: The grid's diagnostic methods, not the paper's: cells of their own on the same paired episodes, never in Table
#: 1 or the paper's heatmap. ``ceiling``: the shared planner over the true simulator (``flowmo.plan.oracle``),
#: perfect prediction, so the best any world model can reach with that planner (the planner's ceiling).
DIAGNOSTIC_REGISTRY = {"ceiling": Method("Planner + true simulator", "#000000", "Ceiling")}
DIAGNOSTICS = tuple(DIAGNOSTIC_REGISTRY)
#: The rungs of the planner's ladder (``flowmo.plan.ladder``): the ceiling degraded one way at a time, the errors
#: common to every candidate first, then each candidate's own at three sizes (``plan.ladder``).
LADDER_RUNGS = ("pose", "velocity", "flow_hidden", "candidate_1", "candidate_2", "candidate_3")
LADDER_LABELS = {"pose": "Pose off (common)", "velocity": "Pose and velocity off (common)",
                 "flow_hidden": "Flow hidden", "candidate_1": "Own velocity error, small",
                 "candidate_2": "Own velocity error, medium", "candidate_3": "Own velocity error, large"}

_ALL_METHODS = {**MODEL_REGISTRY, **LOS_REGISTRY, **DIAGNOSTIC_REGISTRY}
LABELS = {m: e.label for m, e in _ALL_METHODS.items()}
COLORS = {m: e.colour for m, e in _ALL_METHODS.items()}
MACROS = {m: e.macro for m, e in _ALL_METHODS.items()}
BOAT_LABELS = {"twin": "Twin-thruster boat", "triangle": "Triangular boat"}
TASK_LABELS = {"reach": "Reach", "station_keeping": "Station keeping", "square": "Square", "zigzag": "Zigzag"}
FLOW_LABELS = {
    "none": "None", "uniform": "Uniform", "vortex": "Vortex", "double_gyre": "Double gyre",
    "source_sink": "Source/sink", "source_sink_pair": "Source-sink pair", "gradient": "Gradient",
    "shear": "Shear", "turbulent_patch": "Turbulent patch", "random_fourier": "Random Fourier",
}

#: Where a training seed's results live (``train.seeds``): seed 0's models, evaluation and learned planning cells
#: under ``results/``, seed s's under ``results/seeds/s/``, in the same layout below it. The workflow's
#: ``{seed_dir}`` wildcard takes these folders (``SEED_DIR_PATTERN``).
SEED_DIR_PATTERN = r"results|results/seeds/[1-9][0-9]*"


def seed_dir(train_seed: int) -> str:
    """The results folder of training seed ``train_seed``."""
    return "results" if int(train_seed) == 0 else f"results/seeds/{int(train_seed)}"


def seed_of(folder: str) -> int:
    """The training seed whose results folder is ``folder`` (``seed_dir``'s inverse)."""
    return 0 if folder == "results" else int(folder.removeprefix("results/seeds/"))


#: The targets of the frozen linear probes (``flowmo.probes``): the paper's three (its representation analysis
#: and probe table), then the flow family, a diagnostic of what the context holds of the flow.
PAPER_PROBE_TARGETS = ("momentum", "local_flow", "drift")
PROBE_TARGETS = (*PAPER_PROBE_TARGETS, "flow_family")

#: The horizons the paper reports (pos@20, pos@60, heading@60).
REPORTED_HORIZONS = (20, 60)


def reported_horizon(h: int, horizon: int) -> int:
    """The step that stands for the paper's horizon ``h`` at a profile whose rollouts are ``horizon`` long.

    pos@60 is the last step when a reduced profile rolls out fewer than 60 steps.
    """
    return min(int(h), int(horizon))
