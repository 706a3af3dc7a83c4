"""The world models on one supervised pose-rollout interface (``flowmo.models.base``).

``MODELS`` names them in the paper's order (the registry, ``flowmo.names.MODEL_REGISTRY``); ``build(name,
cfg)`` makes one from the ``models.<name>`` config section.
"""

from __future__ import annotations

import importlib

from flowmo.models.base import WorldModel, n_params
from flowmo.names import LABELS, MODEL_REGISTRY, MODELS


def _class(spec: str) -> type[WorldModel]:
    module, name = spec.split(":")
    return getattr(importlib.import_module(module), name)


CLASSES = {m: _class(e.cls) for m, e in MODEL_REGISTRY.items()}
#: Parameter counts reported by the paper (its four models).
PAPER_PARAMS = {m: e.paper_params for m, e in MODEL_REGISTRY.items() if e.paper_params is not None}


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
    """Every model's parameter count beside the paper's (empty for a model that is not the paper's), as the CSV
    ``table``; returns its text."""
    from flowmo.io import write_csv

    rows = []
    for m in MODELS:
        n = n_params(build(m, model_section(cfg, m)))
        paper = PAPER_PARAMS.get(m)
        rows.append([m, LABELS[m], n, "" if paper is None else paper,
                     "" if paper is None else f"{100 * (n / paper - 1):.3f}"])
    return write_csv(table, ("model", "label", "params", "paper_params", "rel_diff_pct"), rows)


__all__ = ["LABELS", "MODELS", "PAPER_PARAMS", "WorldModel", "build", "model_section", "n_params",
           "write_param_table"]
