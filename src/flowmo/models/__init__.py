"""The four world models on one supervised pose-rollout interface (``flowmo.models.base``).

``MODELS`` names them in the paper's order; ``build(name, cfg)`` makes one
from the ``models.<name>`` config section.
"""

from __future__ import annotations

from flowmo.models.base import CONTEXTS, WorldModel, n_params
from flowmo.models.flowmo import FlowMoWM
from flowmo.models.lewm import LeWM
from flowmo.models.rssm import RSSM
from flowmo.models.tdmpc2 import TDMPC2
from flowmo.names import LABELS as NAMES_LABELS
from flowmo.names import MODELS

CLASSES = {"flowmo": FlowMoWM, "lewm": LeWM, "rssm": RSSM, "tdmpc2": TDMPC2}
LABELS = {m: NAMES_LABELS[m] for m in MODELS}
assert tuple(CLASSES) == MODELS
#: Parameter counts reported by the paper.
PAPER_PARAMS = {"flowmo": 663_964, "lewm": 664_612, "rssm": 664_644, "tdmpc2": 667_780}


def build(name: str, cfg: dict) -> WorldModel:
    """The world model ``name`` from its config section (``cfg["models"][name]`` or that section itself)."""
    if name not in CLASSES:
        raise ValueError(f"unknown model {name!r}; expected one of {MODELS}")
    section = cfg["models"][name] if "models" in cfg else cfg
    return CLASSES[name](section)


def model_section(cfg: dict, name: str) -> dict:
    """A model's architecture: its own section plus the shared encoder and pose-head settings."""
    m = cfg["models"]
    return {**m[name], "channels": list(m["encoder_channels"]), "head_hidden": m["head_hidden"]}


def write_param_table(cfg: dict, table) -> str:
    """The four models' parameter counts beside the paper's, as the CSV ``table``; returns its text."""
    from flowmo.io import write_csv

    rows = []
    for m in MODELS:
        n = n_params(build(m, model_section(cfg, m)))
        rows.append([m, LABELS[m], n, PAPER_PARAMS[m], f"{100 * (n / PAPER_PARAMS[m] - 1):.3f}"])
    return write_csv(table, ("model", "label", "params", "paper_params", "rel_diff_pct"), rows)


__all__ = ["CONTEXTS", "LABELS", "MODELS", "PAPER_PARAMS", "WorldModel", "build", "model_section", "n_params",
           "write_param_table"]
