"""The paper's names for the models and planning methods, in its order (no torch, no numpy: cheap to import).

``flowmo.models`` builds the four world models named here; ``flowmo.plan`` runs all eight methods; tables and
figures print the labels.
"""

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
