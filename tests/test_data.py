"""Episodes and dataset files (flowmo.sim.episodes, flowmo.data)."""

import json
import shutil

import numpy as np
import pytest
from conftest import profile

from flowmo import config
from flowmo.data import DatasetError, build_episodes, generate_dataset, load_dataset
from flowmo.sim import BOATS, FLOW_FAMILIES, rollout
from flowmo.sim.episodes import MODES, sample_episode, simulate


@pytest.fixture(scope="module")
def small_cfg():
    cfg = profile("test")
    cfg["data"]["train_episodes"] = 30
    cfg["data"]["test_episodes"] = 12
    return cfg


@pytest.fixture(scope="module")
def datasets(small_cfg, tmp_path_factory):
    root = tmp_path_factory.mktemp("data")
    return {s: generate_dataset(small_cfg, s, root / s, log=lambda m: None) for s in ("train", "test")}


def _files(path):
    return {f.name: f.read_bytes() for f in sorted(path.iterdir())}


def test_generation_is_byte_identical(small_cfg, datasets, tmp_path):
    again = generate_dataset(small_cfg, "train", tmp_path / "train", log=lambda m: None)
    assert _files(again) == _files(datasets["train"])


def test_episode_does_not_depend_on_its_batch(small_cfg):
    sim, data = small_cfg["sim"], small_cfg["data"]
    specs = [sample_episode(small_cfg["seed"], "train", i, sim, data) for i in range(12)]
    whole = simulate(specs, sim["dt"], sim["substeps"])
    part = simulate(specs[5:9], sim["dt"], sim["substeps"])
    for k in whole:
        np.testing.assert_allclose(whole[k][5:9], part[k], rtol=1e-12, atol=1e-12)


def test_stored_states_replay_from_stored_actions(small_cfg, datasets):
    ds = load_dataset(datasets["train"])
    sim = small_cfg["sim"]
    for i in range(ds.n_episodes):
        spec = sample_episode(small_cfg["seed"], "train", i, sim, small_cfg["data"])
        assert BOATS[ds["boat"][i]] == spec.boat and FLOW_FAMILIES[ds["flow_family"][i]] == spec.flow.family
        replay = rollout(spec.boat, ds["params"][i], spec.flow, ds["states"][i, 0], ds["actions"][i],
                         sim["dt"], sim["substeps"])
        np.testing.assert_allclose(replay, ds["states"][i], rtol=1e-9, atol=1e-9)
        np.testing.assert_allclose(spec.flow.velocity(ds["states"][i, :, :2]), ds["local_flow"][i], atol=1e-12)


def test_dataset_contents(small_cfg, datasets):
    ds = load_dataset(datasets["train"], expect={"split": "train", "steps": small_cfg["data"]["steps"]})
    n, T = small_cfg["data"]["train_episodes"], small_cfg["data"]["steps"]
    assert ds["states"].shape == (n, T + 1, 9) and ds["actions"].shape == (n, T, 3)
    assert np.all(np.abs(ds["actions"]) <= 1.0)
    assert np.all(ds["actions"][ds["boat"] == BOATS.index("twin")][..., 2] == 0.0)
    xy = ds["states"][..., :2]
    assert xy.min() >= 0.0 and xy.max() <= 10.0
    lf = ds["local_flow"]
    np.testing.assert_allclose(ds["drift"][:, :2], lf.mean(axis=1))
    np.testing.assert_allclose(ds["drift"][:, 2], np.linalg.norm(lf, axis=-1).mean(axis=1))
    names = ds.manifest["flow_param_names"]
    for i in range(n):
        fam = FLOW_FAMILIES[ds["flow_family"][i]]
        k = len(names[fam])
        assert np.all(np.isfinite(ds["flow_params"][i, :k])) and np.all(np.isnan(ds["flow_params"][i, k:]))
    passive = ds["mode"] == MODES.index("passive_drift")
    assert np.all(ds["actions"][passive] == 0.0)


def test_mode_proportions_follow_the_config(small_cfg):
    cfg = json.loads(json.dumps(small_cfg))
    cfg["data"]["modes"] = {m: (1.0 if m == "push_and_coast" else 0.0) for m in MODES}
    cfg["data"]["boats"] = {"twin": 0.0, "triangle": 1.0}
    cfg["data"]["train_episodes"] = 6
    cols, _ = build_episodes(cfg, "train")
    assert np.all(cols["mode"] == MODES.index("push_and_coast"))
    assert np.all(cols["boat"] == BOATS.index("triangle"))
    coast = np.all(cols["actions"] == 0.0, axis=-1).mean()
    assert 0.2 < coast < 0.9, "pushes alternate with coasts"


def _random_action_specs(small_cfg, n=40, steps=None, **random_action):
    data = json.loads(json.dumps(small_cfg["data"]))
    data["steps"] = steps or data["steps"]
    data["modes"] = {m: float(m == "random_action") for m in MODES}
    data["random_action"].update(random_action)
    return [sample_episode(small_cfg["seed"], "train", i, small_cfg["sim"], data) for i in range(n)]


@pytest.mark.parametrize("hold", [3.0, 15.0])
def test_the_random_action_hold_is_the_mean_run_of_a_command(small_cfg, hold):
    runs = []
    for spec in _random_action_specs(small_cfg, steps=1500, hold=[hold, hold]):
        a = spec.open_actions[:, 0]
        change = np.flatnonzero(np.diff(a) != 0)
        runs += np.diff(change).tolist()  # complete runs only: between two changes
    assert len(runs) > 2000
    assert abs(np.mean(runs) / hold - 1) < 0.15, f"held {np.mean(runs):.2f} steps on average, not {hold}"


def test_coloured_random_actions_are_blocks_of_the_planners_kind(small_cfg):
    cfg = config.default_config()
    ra, planner = cfg["data"]["random_action"], cfg["plan"]["planner"]
    drawn_as = (planner["horizon"], planner["init_std"], planner["noise_beta"])
    assert (ra["block"], ra["spread"], ra["beta"]) == drawn_as, "the default's coloured commands are drawn as the " \
        "default planner samples its candidates"
    flat = _random_action_specs(small_cfg, 12, spectrum="coloured", block=30, spread=0.0)
    T = flat[0].open_actions.shape[0]
    for spec in flat:  # no noise: one mean per block, changing exactly at the block's edges
        a = spec.open_actions
        assert np.all(np.abs(a) <= 1.0) and (spec.boat != "twin" or np.all(a[:, 2] == 0))
        changes = np.flatnonzero(np.any(np.diff(a[:, :2], axis=0) != 0, axis=1)) + 1
        assert changes.tolist() == list(range(30, T, 30))
    lag1 = {}
    for beta in (0.0, 2.0):
        a = np.stack([s.open_actions[:270, 0] for s in _random_action_specs(
            small_cfg, 12, steps=270, spectrum="coloured", block=45, spread=0.2, beta=beta)])
        d = a.reshape(-1, 45)
        d = d - d.mean(axis=1, keepdims=True)  # each block's noise about its mean
        lag1[beta] = np.corrcoef(d[:, :-1].ravel(), d[:, 1:].ravel())[0, 1]
    assert lag1[0.0] < 0.1 and lag1[2.0] > 0.8, f"white noise is rough, 1/f^2 noise smooth: {lag1}"


def test_the_pilots_noise_scale_follows_the_config(small_cfg):
    data = json.loads(json.dumps(small_cfg["data"]))
    data["modes"] = {m: float(m == "goal_seeking") for m in MODES}
    data["pilot"]["noise"] = [0.125, 0.125]
    specs = [sample_episode(small_cfg["seed"], "train", i, small_cfg["sim"], data) for i in range(6)]
    assert all(s.pilot[2] == 0.125 for s in specs)
    data["pilot"]["theta"] = 1.0  # no memory: white noise of variance 2 / (2 - theta) = 2
    x = np.concatenate([sample_episode(small_cfg["seed"], "train", i, small_cfg["sim"], data).noise[:, 0]
                        for i in range(6)])
    assert abs(np.corrcoef(x[:-1], x[1:])[0, 1]) < 0.1 and abs(x.std() / np.sqrt(2) - 1) < 0.1


def test_splits_share_no_episode(datasets):
    tr, te = load_dataset(datasets["train"]), load_dataset(datasets["test"])
    assert not set(tr["seed"].tolist()) & set(te["seed"].tolist())
    assert len(set(tr["seed"].tolist())) == tr.n_episodes
    for a in te["params"]:
        assert not np.any(np.all(np.isclose(tr["params"], a), axis=1)), "no parameter draw is shared"
    assert not np.any([np.allclose(tr["states"][i, 0], te["states"][j, 0])
                       for i in range(tr.n_episodes) for j in range(te.n_episodes)])


def test_the_validation_split_is_drawn_like_the_test_split_from_seeds_of_its_own(small_cfg, datasets):
    from flowmo.data import split_config
    from flowmo.names import VALIDATION

    drawn, n = split_config(small_cfg, VALIDATION)
    assert n == small_cfg["data"]["test_episodes"] and drawn == split_config(small_cfg, "test")[0]
    cols, _ = build_episodes(small_cfg, VALIDATION)
    for split in ("train", "test"):
        other = load_dataset(datasets[split])
        assert not set(cols["seed"].tolist()) & set(other["seed"].tolist()), f"no episode shared with {split}"
        assert not np.any([np.allclose(cols["states"][i, 0], other["states"][j, 0])
                           for i in range(n) for j in range(other.n_episodes)])
    with pytest.raises(ValueError, match="validation"):
        split_config(small_cfg, "valid")


@pytest.fixture
def copy_of(datasets, tmp_path):
    def make(split="train"):
        dst = tmp_path / f"copy-{split}"
        shutil.copytree(datasets[split], dst)
        return dst
    return make


def test_truncated_file_is_refused(copy_of):
    ds = copy_of()
    f = ds / "states.npy"
    f.write_bytes(f.read_bytes()[:-100])
    with pytest.raises(DatasetError, match=r"states\.npy.*sha256"):
        load_dataset(ds)


def test_tampered_file_is_refused(copy_of):
    ds = copy_of()
    f = ds / "actions.npy"
    b = bytearray(f.read_bytes())
    b[-3] ^= 0xFF
    f.write_bytes(bytes(b))
    with pytest.raises(DatasetError, match=r"actions\.npy"):
        load_dataset(ds)


def test_file_from_another_dataset_is_refused(copy_of, datasets):
    ds = copy_of("train")
    shutil.copy(datasets["test"] / "params.npy", ds / "params.npy")
    with pytest.raises(DatasetError, match=r"params\.npy"):
        load_dataset(ds)


def test_missing_pieces_and_mismatch_are_refused(copy_of, tmp_path):
    ds = copy_of()
    (ds / "mode.npy").unlink()
    with pytest.raises(DatasetError, match=r"mode\.npy.*missing"):
        load_dataset(ds)
    ds2 = copy_of("test")
    with pytest.raises(DatasetError, match="split is 'test', expected 'train'"):
        load_dataset(ds2, expect={"split": "train"})
    (ds2 / "manifest.json").write_text("{not json")
    with pytest.raises(DatasetError, match="manifest.json.*JSON"):
        load_dataset(ds2)
    with pytest.raises(DatasetError, match="missing"):
        load_dataset(tmp_path / "nothing-here")


def test_killed_generation_leaves_no_finished_looking_output(small_cfg, tmp_path, monkeypatch):
    import flowmo.data as data

    def boom(*a, **k):
        raise KeyboardInterrupt

    monkeypatch.setattr(data, "_sha256", boom)
    with pytest.raises(KeyboardInterrupt):
        generate_dataset(small_cfg, "test", tmp_path / "test", log=lambda m: None)
    assert list(tmp_path.iterdir()) == []
