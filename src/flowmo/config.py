"""Configuration: loading, merging and validation against the workflow's schema.

The schema (``workflow/schemas/config.schema.yaml``) documents every key and
is the single source of truth for what a config may contain; the default
profile (``config/config.yaml``) is complete, and the other profiles
(``config/paper.yaml``, ``config/test.yaml``) list only what they change:
profiles are merged key by key in the order given, as Snakemake merges
``--configfile`` files over the Snakefile's ``configfile:``.

The package is installed in editable mode from the repository, and finds the
schema and the default profile beside ``src/``.
"""

from __future__ import annotations

import copy
import functools
import hashlib
import json
from pathlib import Path

import yaml

from flowmo.errors import FlowmoError

REPO_ROOT = Path(__file__).resolve().parents[2]
SCHEMA_PATH = REPO_ROOT / "workflow" / "schemas" / "config.schema.yaml"
DEFAULT_CONFIG_PATH = REPO_ROOT / "config" / "config.yaml"


#: The environment variable through which the workflow hands its jobs the path of the run config.
RUN_CONFIG_VARIABLE = "FLOWMO_RUN_CONFIG"


class ConfigError(FlowmoError, ValueError):
    """A config that does not match the schema or is inconsistent."""


def _read_yaml(path: Path) -> dict:
    try:
        with open(path) as f:
            data = yaml.safe_load(f)
    except FileNotFoundError:
        raise ConfigError(f"config file {path} does not exist") from None
    except yaml.YAMLError as e:
        raise ConfigError(f"config file {path} is not valid YAML: {e}") from None
    if not isinstance(data, dict):
        raise ConfigError(f"config file {path} must hold a mapping at top level")
    return data


@functools.lru_cache(maxsize=1)
def _schema() -> dict:
    if not SCHEMA_PATH.exists():
        raise ConfigError(f"config schema {SCHEMA_PATH} not found (is flowmo installed in editable mode?)")
    return _read_yaml(SCHEMA_PATH)


@functools.lru_cache(maxsize=1)
def _default() -> dict:
    cfg = _read_yaml(DEFAULT_CONFIG_PATH)
    validate(cfg)
    return cfg


def default_config() -> dict:
    """The validated default profile (a fresh copy)."""
    return copy.deepcopy(_default())


def merge(base: dict, override: dict) -> dict:
    """Recursive key-by-key merge: mappings merge, everything else replaces."""
    out = copy.deepcopy(base)
    for k, v in override.items():
        if isinstance(v, dict) and isinstance(out.get(k), dict):
            out[k] = merge(out[k], v)
        else:
            out[k] = copy.deepcopy(v)
    return out


def load(paths) -> dict:
    """Merge the config files ``paths`` in order and validate the result."""
    cfg: dict = {}
    for p in paths:
        cfg = merge(cfg, _read_yaml(Path(p)))
    validate(cfg)
    return cfg


def _key(path) -> str:
    return ".".join(str(p) for p in path) or "<top level>"


def validate(cfg: dict) -> dict:
    """Check a whole config against the schema, then what a schema cannot say (``_check_semantics``).

    Raises ConfigError naming the offending key. Returns ``cfg``. The workflow calls it once, when it
    starts; a ``flowmo`` verb run by hand calls it on the profiles it is given.
    """
    import jsonschema

    sch = _schema()
    validator = jsonschema.Draft202012Validator(sch)
    errors = sorted(validator.iter_errors(cfg), key=lambda e: list(map(str, e.absolute_path)))
    if errors:
        e = errors[0]
        where = _key(e.absolute_path)
        if e.validator == "additionalProperties":
            extra = sorted(set(e.instance) - set(e.schema.get("properties", {})))
            msg = f"unknown config key(s) {', '.join(_key([*e.absolute_path, k]) for k in extra)}"
        elif e.validator == "required":
            msg = f"missing config key {_key([*e.absolute_path, e.message.split(chr(39))[1]])}"
        else:
            msg = f"config key {where}: {e.message}"
        raise ConfigError(msg + (f" (and {len(errors) - 1} more problem(s))" if len(errors) > 1 else ""))
    _check_semantics(cfg)
    return cfg


def _walk_ranges(node, path):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _walk_ranges(v, [*path, k])
    elif isinstance(node, list) and len(node) == 2 and all(isinstance(x, (int, float)) for x in node):
        yield path, node


def _check_semantics(cfg: dict) -> None:
    """What JSON schema cannot say: every registered model has its architecture section and no other model
    does, ranges (the simulator's and the data's) are ordered, proportions
    have a positive sum, the checkpoint interval is a multiple of the logging interval, the training seeds
    hold seed 0, and every method's planner is consistent."""
    from flowmo.stages import planner_for

    for path, (lo, hi) in [*_walk_ranges(cfg["sim"], ["sim"]), *_walk_ranges(cfg["data"], ["data"])]:
        if lo > hi:
            raise ConfigError(f"config key {_key(path)}: range [{lo}, {hi}] has low > high")
    _check_ood(cfg)
    for key in ("boats", "modes", "flow_families"):
        if not sum(cfg["data"][key].values()) > 0:
            raise ConfigError(f"config key data.{key}: proportions must have a positive sum")
    from flowmo.names import MODELS

    shared = {"encoder_channels", "head_hidden"}
    missing = [m for m in MODELS if m not in cfg["models"]]
    if missing:
        raise ConfigError(f"config key models: no architecture section for the registered model(s) {missing}")
    unknown = sorted(set(cfg["models"]) - shared - set(MODELS))
    if unknown:
        raise ConfigError(f"config key models.{unknown[0]}: not a registered world model (flowmo.names."
                          f"MODEL_REGISTRY holds {', '.join(MODELS)})")
    tc = cfg["train"]
    if tc["checkpoint_every"] % tc["log_every"]:
        raise ConfigError(f"config key train.checkpoint_every: {tc['checkpoint_every']} is not a multiple of "
                          f"train.log_every ({tc['log_every']})")
    if 0 not in tc["seeds"]:
        raise ConfigError(f"config key train.seeds: {tc['seeds']} lacks seed 0, whose run the tables and figures "
                          f"show (list it first, e.g. [0, {', '.join(map(str, tc['seeds']))}])")
    if cfg["plan"]["rollout"] == "onnxruntime" and cfg["plan"]["device"] == "cuda":
        raise ConfigError("config key plan.rollout: onnxruntime runs the learned cells' rollouts on the CPU, but "
                          "plan.device is 'cuda'; set plan.rollout: torch to plan on the GPU, or plan.device: auto")
    for method in [None, *sorted(cfg["plan"]["overrides"])]:
        where = f"plan.overrides.{method}" if method else "plan.planner"
        settings = planner_for(cfg, method)
        if settings["elites"] > settings["candidates"]:
            raise ConfigError(f"config key {where}.elites: {settings['elites']} elites of only "
                              f"{settings['candidates']} candidates")
        if settings["carry_elites"] > min(settings["elites"], settings["candidates"] - 1):
            raise ConfigError(f"config key {where}.carry_elites: {settings['carry_elites']} carried sequences, "
                              f"more than the {settings['elites']} elites or the {settings['candidates']} - 1 "
                              f"candidates beside the incumbent")
        if settings["replan_every"] > settings["horizon"]:
            raise ConfigError(f"config key {where}.replan_every: {settings['replan_every']} executed steps "
                              f"exceed the planned horizon ({settings['horizon']})")


def _check_ood(cfg: dict) -> None:
    """Every split of ``ood.splits`` lies outside the training distribution: each of its ``flows`` ranges
    replaces an existing range of ``sim.flows`` and overlaps it at most at an edge; a split without ranges
    draws only families the training split never draws (weight 0 in ``data.flow_families``)."""
    train_ranges = {tuple(path[2:]): r for path, r in _walk_ranges(cfg["sim"]["flows"], ["sim", "flows"])}
    for name, split in cfg["ood"]["splits"].items():
        where = f"ood.splits.{name}"
        for path, node in _walk_leaves(split["flows"], []):
            key = f"{where}.flows.{'.'.join(path)}"
            if tuple(path) not in train_ranges:
                raise ConfigError(f"config key {key}: not a range of sim.flows (the split's flows replace "
                                  f"ranges of sim.flows: {', '.join('.'.join(k) for k in train_ranges)})")
            if not (isinstance(node, list) and len(node) == 2 and all(isinstance(x, (int, float)) for x in node)):
                raise ConfigError(f"config key {key}: {node!r} is not a [low, high] range")
            lo, hi = node
            tlo, thi = train_ranges[tuple(path)]
            if lo > hi:
                raise ConfigError(f"config key {key}: range [{lo}, {hi}] has low > high")
            if max(lo, tlo) < min(hi, thi):
                raise ConfigError(f"config key {key}: [{lo}, {hi}] overlaps the training range "
                                  f"sim.flows.{'.'.join(path)} [{tlo}, {thi}]; a split outside the training "
                                  "distribution may touch it only at an edge")
        if not split["flows"]:
            seen = [f for f in split["families"] if cfg["data"]["flow_families"][f] > 0]
            if seen:
                raise ConfigError(f"config key {where}: no flow range changed and families {seen} are in the "
                                  "training split (data.flow_families): the split is not outside the training "
                                  "distribution")


def _walk_leaves(node, path):
    if isinstance(node, dict):
        for k, v in node.items():
            yield from _walk_leaves(v, [*path, k])
    else:
        yield path, node


def write_run_config(cfg: dict, folder) -> Path:
    """The validated config of a workflow run as ``folder/config-<hash>.json``, named by its content.

    The workflow writes it once, when it starts, and every job reads it (``read_run_config``); the name is
    the hash of the text, so runs with different configs never share a file and a damaged file is refused.
    """
    from flowmo.io import atomic_write_text

    text = json.dumps(cfg, sort_keys=True, separators=(",", ":"))
    path = Path(folder) / f"config-{hashlib.sha256(text.encode()).hexdigest()[:16]}.json"
    if not path.exists() or path.read_text() != text:
        atomic_write_text(path, text)
    return path


def read_run_config(path) -> dict:
    """A run config written by ``write_run_config`` (validated when the workflow started), checked against
    its name."""
    path = Path(path)
    try:
        text = path.read_text()
    except FileNotFoundError:
        raise ConfigError(f"run config {path} does not exist") from None
    if not path.name == f"config-{hashlib.sha256(text.encode()).hexdigest()[:16]}.json":
        raise ConfigError(f"run config {path} does not match its name: damaged or edited by hand")
    return json.loads(text)
