"""The paper's named things, each defined once, in the paper's order (no torch, no numpy: cheap to import).

Boats, tasks, flow families, the dataset splits, the four world models and the eight planning methods, with
the labels that tables and figures print. ``flowmo.sim`` builds the boats and flows named here,
``flowmo.plan`` the tasks and methods, ``flowmo.models`` the models; the workflow's wildcards come from here.
"""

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

#: The four learned world models: FlowMo-WM and the three parameter-matched comparison models.
MODELS = ("flowmo", "lewm", "rssm", "tdmpc2")
#: The four LOS reference controllers (``flowmo.plan.los``).
LOS_METHODS = ("pid_los", "noflow_los", "estimator_los", "oracle_los")
#: The planning grid's methods: the learned planners above, the LOS references below (the paper's table order).
METHODS = MODELS + LOS_METHODS

LABELS = {
    "flowmo": "FlowMo-WM",
    "lewm": "LeWorldModel",
    "rssm": "PlaNet/RSSM",
    "tdmpc2": "TD-MPC2",
    "pid_los": "PID/LOS",
    "noflow_los": "No-Flow LOS",
    "estimator_los": "Current-Estimator LOS",
    "oracle_los": "Oracle-Flow LOS",
}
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
