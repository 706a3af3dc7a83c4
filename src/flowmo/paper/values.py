"""The paper's own numbers (``paper/flowmo-wm.tex``), each written once: what the claims check compares with.

No numpy, no torch: cheap to import. The parameter counts are the model registry's (``flowmo.names.MODEL_REGISTRY``).
"""

from __future__ import annotations

#: Table 1 (tab:planning_summary): (success %, final distance, energy, steps) per (method, boat).
TABLE1 = {
    ("flowmo", "twin"): (97.5, 0.608, 232.9, 268.6), ("flowmo", "triangle"): (99.5, 0.520, 209.4, 218.1),
    ("lewm", "twin"): (91.5, 0.790, 343.2, 300.9), ("lewm", "triangle"): (94.7, 0.701, 327.4, 225.7),
    ("rssm", "twin"): (84.0, 1.062, 331.1, 299.8), ("rssm", "triangle"): (97.9, 0.623, 248.2, 223.8),
    ("tdmpc2", "twin"): (86.2, 1.065, 300.4, 302.6), ("tdmpc2", "triangle"): (98.8, 0.564, 274.0, 203.1),
    ("pid_los", "twin"): (85.4, 0.699, 210.5, 300.6), ("pid_los", "triangle"): (100.0, 0.498, 162.4, 320.8),
    ("noflow_los", "twin"): (51.1, 1.117, 120.0, 194.9), ("noflow_los", "triangle"): (100.0, 0.499, 144.3, 289.7),
    ("estimator_los", "twin"): (91.2, 0.626, 198.7, 298.5),
    ("estimator_los", "triangle"): (100.0, 0.505, 149.3, 286.1),
    ("oracle_los", "twin"): (50.7, 1.128, 131.2, 201.1), ("oracle_los", "triangle"): (100.0, 0.513, 141.6, 288.8),
}
#: Table 1's columns, in its order, with the direction that is better (its bold marks the best per block).
TABLE1_QUANTITIES = (("success_pct", "higher"), ("final_distance", "lower"), ("energy", "lower"), ("steps", "lower"))

#: Results text: prediction (pos in m, heading in rad), the closest comparison model named, the gains (%).
PREDICTION = {"pos@20": 0.151, "pos@60": 0.344, "heading@60": 0.110}
CLOSEST = {"pos@20": ("tdmpc2", 0.223), "pos@60": ("rssm", 0.426), "heading@60": (None, 0.122)}
GAIN_PCT = {"pos@20": 32.0, "pos@60": 19.0}
#: Context ablations: FlowMo-WM's pos@h with zero and shuffled context (inferred: ``PREDICTION``).
ABLATION = {("zero", 20): 0.441, ("zero", 60): 0.840, ("shuffled", 20): 0.563, ("shuffled", 60): 1.100}
#: Representation analysis: momentum's R^2 from [z, c]; local flow and drift are "near-zero" (no value given).
PROBE_MOMENTUM_R2 = 0.667
#: Planning text: success % over both boats (FlowMo-WM: 3,940 of 4,000).
PLAN_SUCCESS_PCT = {"flowmo": 98.5, "lewm": 93.1, "tdmpc2": 92.5, "rssm": 91.0}

#: Protocol counts the text states (Training and Evaluation, Table 1's and the figures' captions).
COUNTS = {
    "train_episodes": 2400, "train_transitions": 720_000, "train_states": 722_400, "test_episodes": 480,
    "test_transitions": 144_000, "valid_windows": 501_600, "window_pool": 393_216, "eval_windows": 16_384,
    "episodes_per_cell": 50, "episodes_per_bar": 500, "episodes_per_heatmap_cell": 200,
    "episodes_per_boat_and_method": 2000,
}
#: The rest of the paper's protocol, as the text states it.
PROTOCOL = {"image_size": 160, "steps": 20_000, "batch": 256, "lr": 3e-4, "history": 32, "horizon": 60,
            "candidates": 512, "planner_horizon": 45, "iterations": 4, "elites": 64}
