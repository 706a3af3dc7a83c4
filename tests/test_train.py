"""Training (flowmo.train): loss decrease, determinism, resume after a kill, refusal of bad files."""

import copy
import json
import os
import signal
import subprocess
import sys
import time

import pytest
import torch

from flowmo.config import REPO_ROOT, load
from flowmo.data import generate_dataset
from flowmo.models import MODELS
from flowmo.train import CheckpointError, TrainingError, load_model, pose_losses, train

TRAIN_SECTIONS = ("seed", "render", "windows", "models", "train")


@pytest.fixture(scope="module")
def cfg():
    return load([REPO_ROOT / "config/config.yaml", REPO_ROOT / "config/test.yaml"])


@pytest.fixture(scope="module")
def data_dir(cfg, tmp_path_factory):
    return generate_dataset(cfg, "train", tmp_path_factory.mktemp("data") / "train", log=lambda m: None)


def run(name, cfg, data_dir, out, **train_overrides):
    cfg = copy.deepcopy(cfg)
    cfg["train"].update(train_overrides)
    out.mkdir(parents=True, exist_ok=True)
    return train(name, cfg, data_dir, out / f"{name}.pt", out / f"{name}.csv", out / "ckpt", log=lambda m: None)


def losses(csv_path):
    rows = csv_path.read_text().splitlines()[1:]
    return [[float(x) for x in r.split(",")[:6]] for r in rows]


def position_error(model, cfg, data_dir):
    """Mean squared normalized-position error of the H-step rollout on a fixed batch of 32 windows."""
    from flowmo.data import load_dataset
    from flowmo.windows import WindowBatcher, draw_pool, window_index

    ds = load_dataset(data_dir)
    H = cfg["windows"]["horizon"]
    w = draw_pool(window_index(ds.n_episodes, ds.steps, H), 32, 99, "probe-batch")
    b = WindowBatcher(ds, H, cfg["render"]["size"]).batch(w, model.offsets)
    with torch.no_grad():
        pred, _ = model.eval()(b["frames"], b["index"], b["hist_actions"], b["fut_actions"])
    return float((pred[:, 1:, :2] - b["target"][:, 1:, :2]).pow(2).sum(-1).mean())


@pytest.mark.parametrize("name", MODELS)
def test_short_training_lowers_the_loss(name, cfg, data_dir, tmp_path):
    from flowmo.models import build
    from flowmo.seeding import int_seed_for
    from flowmo.train import model_section

    torch.manual_seed(int_seed_for(cfg["seed"], "init", name))  # the initial weights training starts from
    before = position_error(build(name, model_section(cfg, name)), cfg, data_dir)
    run(name, cfg, data_dir, tmp_path, steps=40, batch=8, log_every=5, checkpoint_every=20, lr=1e-3)
    rows = losses(tmp_path / f"{name}.csv")
    assert len(rows) == 8 and rows[-1][0] == 40
    assert rows[-1][1] < rows[0][1], "the training loss falls"
    model, meta = load_model(tmp_path / f"{name}.pt", expect_model=name, cfg=cfg)
    assert not model.training and meta["step"] == 40
    after = position_error(model, cfg, data_dir)
    assert after < 0.5 * before, f"{name}: rollout position error {before:.4f} -> {after:.4f}"


def test_training_is_deterministic(cfg, data_dir, tmp_path):
    run("rssm", cfg, data_dir, tmp_path / "a")
    run("rssm", cfg, data_dir, tmp_path / "b")
    assert (tmp_path / "a/rssm.pt").read_bytes() == (tmp_path / "b/rssm.pt").read_bytes()
    la, lb = losses(tmp_path / "a/rssm.csv"), losses(tmp_path / "b/rssm.csv")
    assert la == lb


def test_resume_after_kill_equals_uninterrupted(cfg, data_dir, tmp_path):
    c = copy.deepcopy(cfg)
    c["train"].update(steps=60, batch=4, checkpoint_every=4, log_every=2)
    ref = tmp_path / "ref"
    run("rssm", c, data_dir, ref, **c["train"])
    out = tmp_path / "killed"
    out.mkdir()
    cmd = [sys.executable, "-m", "flowmo", "train", "--model", "rssm", "--data", str(data_dir),
           "--out", str(out / "rssm.pt"), "--metrics", str(out / "rssm.csv"), "--checkpoints", str(out / "ckpt"),
           "--threads", str(torch.get_num_threads()),
           "--config-json", json.dumps({s: c[s] for s in TRAIN_SECTIONS})]
    proc = subprocess.Popen(cmd, stdout=subprocess.DEVNULL, stderr=subprocess.DEVNULL)
    deadline = time.time() + 120
    while time.time() < deadline and not any((out / "ckpt").glob("*.pt")):
        time.sleep(0.05)
    time.sleep(0.3)
    os.kill(proc.pid, signal.SIGKILL)
    proc.wait()
    assert not (out / "rssm.pt").exists(), "killed before the end"
    assert any((out / "ckpt").glob("*.pt")), "a checkpoint was written"
    done = subprocess.run(cmd, capture_output=True, text=True)
    assert done.returncode == 0, done.stderr
    assert "resuming from" in done.stdout
    assert (out / "rssm.pt").read_bytes() == (ref / "rssm.pt").read_bytes()
    assert losses(out / "rssm.csv") == losses(ref / "rssm.csv")
    assert not list((out / "ckpt").glob("*.pt")), "the resume checkpoint is removed at the end"


def test_bad_model_files_are_refused(cfg, data_dir, tmp_path):
    run("lewm", cfg, data_dir, tmp_path)
    good = tmp_path / "lewm.pt"
    with pytest.raises(CheckpointError, match="holds model 'lewm', expected 'flowmo'"):
        load_model(good, expect_model="flowmo")
    other = copy.deepcopy(cfg)
    other["models"]["lewm"]["latent"] = 64
    with pytest.raises(CheckpointError, match="architecture"):
        load_model(good, cfg=other)
    bad = tmp_path / "truncated.pt"
    bad.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(CheckpointError, match="truncated.pt: unreadable or corrupt"):
        load_model(bad)
    pickled = tmp_path / "pickled.pt"
    torch.save({"format": "flowmo-model", "version": 1, "payload": object()}, pickled)
    with pytest.raises(CheckpointError, match="corrupt"):
        load_model(pickled)  # weights_only=True refuses arbitrary objects
    with pytest.raises(CheckpointError, match="missing"):
        load_model(tmp_path / "nothing.pt")


def test_tampered_resume_checkpoint_is_refused(cfg, data_dir, tmp_path):
    c = copy.deepcopy(cfg)
    ckdir = tmp_path / "ckpt"
    import flowmo.train as tr

    real = tr.train
    with pytest.raises(KeyboardInterrupt):
        orig_save = tr._save

        def save_then_stop(obj, path):
            orig_save(obj, path)
            if obj["format"] == tr.CKPT_FORMAT:
                raise KeyboardInterrupt

        tr._save = save_then_stop
        try:
            real("flowmo", c, data_dir, tmp_path / "m.pt", tmp_path / "m.csv", ckdir, log=lambda m: None)
        finally:
            tr._save = orig_save
    (ck,) = ckdir.glob("*.pt")
    obj = torch.load(ck, weights_only=True)
    obj["fingerprint"] = "0" * 64
    torch.save(obj, ck)
    with pytest.raises(CheckpointError, match="fingerprint does not match"):
        real("flowmo", c, data_dir, tmp_path / "m.pt", tmp_path / "m.csv", ckdir, log=lambda m: None)


def test_non_finite_loss_stops_naming_the_step(cfg, data_dir, tmp_path, monkeypatch):
    import flowmo.train as tr

    calls = {"n": 0}

    def poisoned(pred, target, w):
        terms = pose_losses(pred, target, w)
        calls["n"] += 1
        if calls["n"] == 4:
            terms["rollout"] = terms["rollout"] * float("nan")
        return terms

    monkeypatch.setattr(tr, "pose_losses", poisoned)
    with pytest.raises(TrainingError, match="loss is nan at step 3"):
        run("tdmpc2", cfg, data_dir, tmp_path)
    assert not (tmp_path / "tdmpc2.pt").exists()


def test_training_refuses_a_test_split(cfg, tmp_path):
    test_dir = generate_dataset(cfg, "test", tmp_path / "test", log=lambda m: None)
    from flowmo.data import DatasetError

    with pytest.raises(DatasetError, match="split is 'test', expected 'train'"):
        run("lewm", cfg, test_dir, tmp_path / "out")
