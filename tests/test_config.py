"""Config loading and validation (flowmo.config, workflow/schemas/config.schema.yaml)."""

import copy

import pytest
import yaml

from flowmo.config import DEFAULT_CONFIG_PATH, REPO_ROOT, ConfigError, load, merge, validate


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
        (["data", "random_action", "hold"], [20, 4], False, "random_action.hold: range \\[20, 4\\] has low > high"),
        (["data", "random_action", "spectrum"], "pink", False, "config key data.random_action.spectrum: 'pink'"),
        (["data", "pilot", "noise"], [0.3, 0.05], False, "data.pilot.noise: range \\[0.3, 0.05\\] has low > high"),
    ],
)
def test_bad_config_is_refused_naming_the_key(cfg, path, value, delete, message):
    with pytest.raises(ConfigError, match=message):
        validate(_mutate(cfg, path, value, delete))


def test_job_config_holds_exactly_what_the_stage_reads(cfg):
    from flowmo.stages import STAGES, job_config

    job = job_config(cfg, "train", model="lewm")
    assert set(job) == {"seed", "render", "windows", "models", "train"}
    assert set(job["models"]) == {"encoder_channels", "head_hidden", "lewm"}, "only this model's architecture"
    los = job_config(cfg, "plan_cell_los", method="pid_los", boat="twin", task="reach", flow="none")
    assert los == {"plan": {"episodes": cfg["plan"]["episodes"], "los": cfg["plan"]["los"]}, "seed": cfg["seed"],
                   "sim": los["sim"]}, "a LOS cell reads the LOS settings, not the learned planner's"
    c = copy.deepcopy(cfg)
    c["plan"]["overrides"] = {"rssm": {"candidates": 96}}
    learned = {m: job_config(c, "plan_cell_learned", method=m, boat="twin", task="reach", flow="none")
               for m in ("rssm", "flowmo")}
    assert learned["rssm"]["plan"]["planner"]["candidates"] == 96, "a method's overrides are merged in"
    assert learned["flowmo"]["plan"]["planner"] == cfg["plan"]["planner"], "and only into its own cells"
    assert "overrides" not in learned["rssm"]["plan"] and "tasks" not in learned["rssm"]["plan"]
    rung = job_config(c, "plan_ladder_rung", rung="pose", boat="twin")
    assert rung["plan"]["planner"] == cfg["plan"]["planner"], "the ladder's planner is the shared one, no method's"
    assert list(job_config(cfg, "generate_dataset", split="train")) == ["data", "seed", "sim"], "sorted keys"
    with pytest.raises(ValueError, match="model 'mpc' is not one of"):
        job_config(cfg, "train", model="mpc")
    for name, st in STAGES.items():  # every stage's paths exist in the default config
        ids = {k: {"split": "train", "model": "flowmo", "method": "flowmo", "boat": "twin", "task": "reach",
                   "flow": "none", "train_seed": 1, "ood": "stronger", "rung": "pose"}[k] for k in st.ids}
        job_config(cfg, name, **ids)


def test_the_hull_scale_reruns_the_stages_that_see_frames_and_no_other(cfg):
    """``render.hull_scale`` changes only the picture: the trainings, evaluations and learned cells (and the
    numbers and claims that gather them) depend on it; the datasets, the LOS cells and the figures of the
    simulator do not."""
    from flowmo.stages import STAGES, job_config

    other = copy.deepcopy(cfg)
    other["render"]["hull_scale"] = 2.5
    ids = {"split": "train", "model": "flowmo", "method": "flowmo", "boat": "twin", "task": "reach", "flow": "none",
           "train_seed": 0, "ood": "stronger", "rung": "pose"}
    changed = {name for name, st in STAGES.items()
               if job_config(cfg, name, **{k: ids[k] for k in st.ids})
               != job_config(other, name, **{k: ids[k] for k in st.ids})}
    # the training rule's two verbs: training, and installing a reference's models (train.from)
    assert changed == {"train", "install_model", "evaluate", "ablation", "probes", "evaluate_ood",
                       "plan_cell_learned", "plan_cells_learned", "ladder_response", "paper_numbers", "claims"}
    for bad in ("large", 0, -1):
        wrong = copy.deepcopy(cfg)
        wrong["render"]["hull_scale"] = bad
        with pytest.raises(ConfigError, match="hull_scale"):
            validate(wrong)


def test_training_seeds_decide_which_jobs_exist_and_no_jobs_config(cfg):
    """``train.seeds`` adds jobs (one training per model and seed) but is in no job's config, so a run's seed-0
    jobs are the same jobs with one seed or three; the seeds must hold seed 0, once each."""
    from flowmo.stages import STAGES, StageError, job_config

    three = copy.deepcopy(cfg)
    three["train"]["seeds"] = [0, 1, 2]
    validate(three)
    ids = {"split": "train", "model": "flowmo", "method": "flowmo", "boat": "twin", "task": "reach", "flow": "none",
           "ood": "stronger", "rung": "pose"}
    for name, st in STAGES.items():
        one = job_config(cfg, name, **{k: ids[k] for k in st.ids if k in ids})
        assert one == job_config(three, name, **{k: ids[k] for k in st.ids if k in ids}), name
        assert "seeds" not in one.get("train", {}), name
    assert job_config(cfg, "train", model="flowmo", train_seed=2) == job_config(cfg, "train", model="flowmo")
    for bad in (-1, True, "1"):
        with pytest.raises(StageError, match="train_seed"):
            job_config(cfg, "train", model="flowmo", train_seed=bad)
    for seeds, match in (([1, 2], "lacks seed 0"), ([0, 0], "non-unique|unique"), ([], "too short|non-empty"),
                         ([0, -1], "minimum|less than")):
        wrong = copy.deepcopy(cfg)
        wrong["train"]["seeds"] = seeds
        with pytest.raises(ConfigError, match=match):
            validate(wrong)


def test_a_rollout_setting_that_cannot_run_is_refused_before_any_job(cfg):
    """plan.rollout outside its choices, and ONNX Runtime's CPU rollouts asked to plan on the GPU, stop at the
    config's validation, naming the key; torch on the GPU, and ONNX Runtime with auto, pass."""
    for rollout, device, match in (("tensorrt", "auto", "plan.rollout"), ("onnxruntime", "cuda", "plan.rollout")):
        wrong = copy.deepcopy(cfg)
        wrong["plan"].update(rollout=rollout, device=device)
        with pytest.raises(ConfigError, match=match):
            validate(wrong)
    for rollout, device in (("torch", "cuda"), ("onnxruntime", "auto")):
        fine = copy.deepcopy(cfg)
        fine["plan"].update(rollout=rollout, device=device)
        validate(fine)


def test_run_config_is_named_by_its_content_and_refused_when_damaged(cfg, tmp_path):
    from flowmo.config import read_run_config, write_run_config

    path = write_run_config(cfg, tmp_path)
    assert read_run_config(path) == cfg
    assert write_run_config(cfg, tmp_path) == path, "the same config, the same file"
    other = copy.deepcopy(cfg)
    other["seed"] += 1
    assert write_run_config(other, tmp_path) != path
    path.write_text(path.read_text().replace('"seed":', '"seed": 1, "x":'))
    with pytest.raises(ConfigError, match="does not match its name"):
        read_run_config(path)


def test_schema_names_the_same_boats_tasks_flows_and_models_as_flowmo_names():
    from flowmo.config import _schema
    from flowmo.names import BOATS, FLOW_FAMILIES, MODELS, TASKS

    props = _schema()["properties"]
    assert tuple(props["sim"]["properties"]["boats"]["required"]) == BOATS
    assert tuple(props["data"]["properties"]["flow_families"]["required"]) == FLOW_FAMILIES
    assert tuple(props["plan"]["properties"]["tasks"]["items"]["enum"]) == TASKS
    assert tuple(props["plan"]["properties"]["flows"]["items"]["enum"]) == FLOW_FAMILIES
    assert tuple(props["plan"]["properties"]["overrides"]["properties"]) == MODELS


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


def test_every_registered_model_needs_its_architecture_section_and_no_other_model_has_one(cfg):
    missing = copy.deepcopy(cfg)
    del missing["models"]["rssm"]
    with pytest.raises(ConfigError, match=r"no architecture section for the registered model\(s\) \['rssm'\]"):
        validate(missing)
    extra = copy.deepcopy(cfg)
    extra["models"]["dreamer"] = {"embed": 64}
    with pytest.raises(ConfigError, match="models.dreamer: not a registered world model"):
        validate(extra)


def test_train_from_is_in_no_jobs_config_and_no_models_fingerprint(cfg):
    """A model installed from a reference is the bytes of the one trained: which of the two a run does changes no
    job's config (so no later stage reruns) and no training's fingerprint."""
    from flowmo.checkpoints import fingerprint
    from flowmo.stages import STAGES, job_config

    other = copy.deepcopy(cfg)
    other["train"]["from"] = "reference/default"
    validate(other)
    ids = {"split": "train", "model": "flowmo", "method": "flowmo", "boat": "twin", "task": "reach", "flow": "none",
           "train_seed": 0, "ood": "stronger", "rung": "pose"}
    for name, st in STAGES.items():
        assert job_config(cfg, name, **{k: ids[k] for k in st.ids}) == \
            job_config(other, name, **{k: ids[k] for k in st.ids}), name
    # and the configs the jobs' are taken from keep every key
    assert other["train"]["from"] == "reference/default" and other["train"]["seeds"] == cfg["train"]["seeds"]
    data = {"columns": {"x": {"sha256": "0" * 64}}}
    assert fingerprint("flowmo", cfg, data) == fingerprint("flowmo", other, data)
    for bad in ("", 3):
        wrong = copy.deepcopy(cfg)
        wrong["train"]["from"] = bad
        with pytest.raises(ConfigError, match="from"):
            validate(wrong)
