"""Config loading and validation (flowmo.config, workflow/schemas/config.schema.yaml)."""

import copy

import pytest
import yaml

from flowmo.config import DEFAULT_CONFIG_PATH, REPO_ROOT, SCHEMA_PATH, ConfigError, load, merge, validate


@pytest.mark.parametrize("profile", ["config.yaml", "paper.yaml", "test.yaml"])
def test_profiles_validate(profile):
    cfg = load([DEFAULT_CONFIG_PATH, REPO_ROOT / "config" / profile])
    assert cfg["sim"]["dt"] > 0


def test_paper_profile_is_the_papers_protocol():
    cfg = load([DEFAULT_CONFIG_PATH, REPO_ROOT / "config" / "paper.yaml"])
    d = cfg["data"]
    assert (d["train_episodes"], d["test_episodes"], d["steps"]) == (2400, 480, 300)
    assert d["train_episodes"] * (d["steps"] + 1) == 722_400 and d["test_episodes"] * d["steps"] == 144_000
    assert cfg["render"]["size"] == 160


def _mutate(cfg, path, value=None, delete=False):
    cfg = copy.deepcopy(cfg)
    node = cfg
    for k in path[:-1]:
        node = node[k]
    if delete:
        del node[path[-1]]
    else:
        node[path[-1]] = value
    return cfg


@pytest.mark.parametrize(
    "path, value, delete, message",
    [
        (["sim", "boats", "twin", "masss"], [1, 2], False, "unknown config key.*sim.boats.twin.masss"),
        (["colour"], "red", False, "unknown config key.*colour"),
        (["sim", "dt"], None, True, "missing config key sim.dt"),
        (["data", "modes", "goal_seeking"], None, True, "missing config key data.modes.goal_seeking"),
        (["data", "steps"], "many", False, "config key data.steps: 'many' is not of type 'integer'"),
        (["data", "steps"], 0, False, "config key data.steps: 0 is less than the minimum"),
        (["sim", "boats", "triangle", "tau"], [0.1], False, "config key sim.boats.triangle.tau"),
        (["sim", "flows", "speed"], [0.5, 0.1], False, "sim.flows.speed: range \\[0.5, 0.1\\] has low > high"),
        (["data", "boats"], {"twin": 0, "triangle": 0}, False, "data.boats: proportions must have a positive sum"),
    ],
)
def test_bad_config_is_refused_naming_the_key(cfg, path, value, delete, message):
    with pytest.raises(ConfigError, match=message):
        validate(_mutate(cfg, path, value, delete))


def test_sections_are_validated_alone(cfg):
    validate({"seed": 1, "sim": cfg["sim"]}, sections=("seed", "sim"))
    with pytest.raises(ConfigError, match="missing config key sim"):
        validate({"seed": 1}, sections=("seed", "sim"))
    with pytest.raises(ConfigError, match="unknown config key.*data"):
        validate({"seed": 1, "sim": cfg["sim"], "data": cfg["data"]}, sections=("seed", "sim"))


def test_snakemake_schema_validation_names_the_key(cfg):
    from snakemake.exceptions import WorkflowError
    from snakemake.utils import validate as sm_validate

    sm_validate(copy.deepcopy(cfg), str(SCHEMA_PATH))
    with pytest.raises(WorkflowError, match="'render' is a required property"):
        sm_validate(_mutate(cfg, ["render"], delete=True), str(SCHEMA_PATH))
    with pytest.raises(WorkflowError, match="'masss' was unexpected"):
        sm_validate(_mutate(cfg, ["sim", "boats", "twin", "masss"], [1, 2]), str(SCHEMA_PATH))


def test_merge_is_recursive():
    assert merge({"a": {"b": 1, "c": 2}, "d": 3}, {"a": {"c": 5}}) == {"a": {"b": 1, "c": 5}, "d": 3}


def test_unreadable_config_files_are_refused(tmp_path):
    bad = tmp_path / "bad.yaml"
    bad.write_text("data: [unclosed")
    with pytest.raises(ConfigError, match="not valid YAML"):
        load([bad])
    with pytest.raises(ConfigError, match="does not exist"):
        load([tmp_path / "nope.yaml"])
    bad.write_text(yaml.safe_dump([1, 2]))
    with pytest.raises(ConfigError, match="mapping"):
        load([bad])
