"""Training (flowmo.train): loss decrease, determinism, resume after a kill, refusal of bad files."""

import copy
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch
import yaml
from conftest import UNIT_ROUNDOFF_32, assert_order_close, one_step, profile, step_windows

from flowmo.checkpoints import CheckpointError, load_model
from flowmo.data import generate_dataset
from flowmo.models import MODELS
from flowmo.train import TrainingError, lr_at, pose_losses, train


@pytest.fixture(scope="module")
def cfg():
    """The quick profile: these tests train their own short runs (the test profile's trained set is the
    workflow fixture's, `held_out`)."""
    return profile("quick")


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


@pytest.mark.parametrize("name", MODELS)
def test_short_training_lowers_the_loss(name, cfg, data_dir, tmp_path):
    run(name, cfg, data_dir, tmp_path, steps=20, batch=8, log_every=5, checkpoint_every=10, lr=1e-3)
    rows = losses(tmp_path / f"{name}.csv")
    assert len(rows) == 4 and rows[-1][0] == 20
    assert rows[-1][1] < rows[0][1], "the training loss falls"
    model, meta = load_model(tmp_path / f"{name}.pt", expect_model=name, cfg=cfg)
    assert not model.training and meta["step"] == 20


@pytest.fixture(scope="module")
def held_out(workdir):
    return held_out_position_errors(workdir, profile("test"))


def held_out_position_errors(workdir, cfg):
    """Mean squared normalized-position error over the H predicted steps of the test split's evaluation
    windows: each trained model of the workflow run, the workspace centre, and holding the current pose."""
    from flowmo.data import load_dataset
    from flowmo.evaluate import encode_all, eval_windows, rollout_all
    from flowmo.windows import WindowBatcher

    ds = load_dataset(workdir / "results" / "data" / "test", expect={"split": "test"})
    windows = eval_windows(ds, cfg)
    batcher = WindowBatcher.for_config(ds, cfg)
    target = batcher.batch(windows, (0,))["target"].double().numpy()[:, :, :2]
    err = {"centre": ((target[:, 1:] - 0.5) ** 2).sum(-1).mean(),
           "hold": ((target[:, 1:] - target[:, :1]) ** 2).sum(-1).mean()}
    for m in MODELS:
        net, _ = load_model(workdir / "results" / "models" / f"{m}.pt", m, cfg)
        state, fut, _ = encode_all(net, batcher, windows, int(cfg["eval"]["batch"]))
        err[m] = ((rollout_all(net, state, fut, 64)[:, 1:, :2] - target[:, 1:]) ** 2).sum(-1).mean()
    return err


def test_the_trivial_predictors_score_as_they_must(held_out):
    err = held_out
    assert 0 < err["hold"] < 0.1 * err["centre"], "holding the pose over 20 steps is far better than the centre"
    assert all(np.isfinite(err[m]) for m in MODELS), err


#: Bar: training must take a model's held-out squared position error below 0.7 times the workspace centre's.
BAR = 0.7
#: Models that do not yet reach the bar within the test profile's training (strict: the day one does, its
#: test fails as an XPASS and the mark must go), with what was measured.
NOT_YET = {"tdmpc2": (
    "TD-MPC2-style's non-residual SimNorm dynamics carry the position slowly, whatever the picture: measured at "
    "the test profile (centre 0.104, bar 0.073), with the hull at its true size 0.100 after 300 steps of batch 8, "
    "0.091 after 500 (the test profile), 0.088 after 600, 0.086 after 1,200 (its current pose by then 0.024: "
    "the rollout loses it), 0.075 after 600 steps of batch 16; with the hull at the paper's pixel size "
    "(render.hull_scale auto) 0.086 after 500, where the other three reach 0.028, 0.038 and 0.044 "
    "(docs/experiments.md section 18, \"TD-MPC2's layers\" and \"The hull at the paper's pixel size\")")}


@pytest.mark.parametrize("name", [pytest.param(m, marks=pytest.mark.xfail(strict=True, reason=NOT_YET[m]))
                                  if m in NOT_YET else m for m in MODELS])
def test_training_beats_the_centre_predictor_on_held_out_windows(name, held_out):
    err = held_out
    assert err[name] < BAR * err["centre"], \
        f"{name}: {err[name]:.4f} is not clearly below the centre's {err['centre']:.4f} (bar {BAR} x centre)"


def adamw_first_step_gap(g_a, g_b, group):
    """How far apart AdamW's first step puts a weight from two gradients, in exact arithmetic: with the bias
    corrections m = g and v = g^2, the step is lr g / (|g| + eps) after the same weight decay, so the gap is
    lr |g_a / (|g_a| + eps) - g_b / (|g_b| + eps)| (up to 2 lr where the two gradients' signs differ)."""
    lr, eps = group["lr"], group["eps"]
    a, b = g_a.double(), g_b.double()
    return lr * (a / (a.abs() + eps) - b / (b.abs() + eps)).abs()


@pytest.mark.parametrize("name", MODELS)
def test_a_step_in_micro_batches_equals_the_whole_batch_step(name, cfg, data_dir):
    """Same windows, loss over the whole batch, the same random draws: equal up to the order of float32 sums
    (the micro-batches' gradients are summed in another order), by the rounding rule of ``assert_order_close``
    against the same step in float64; then AdamW's update from each gradient exactly as its arithmetic says."""
    from flowmo.data import load_dataset
    from flowmo.windows import WindowBatcher

    ds = load_dataset(data_dir)
    batcher = WindowBatcher(ds, cfg["windows"]["horizon"], cfg["render"]["size"])
    windows = step_windows(ds, cfg["windows"]["horizon"])
    loss0, g0, w0, rng0, group = one_step(name, cfg, batcher, windows, 0)
    loss3, g3, w3, rng3, _ = one_step(name, cfg, batcher, windows, 3)  # 3: parts of 3, 3, 3 and 1 windows
    loss64, g64, _, _, _ = one_step(name, cfg, batcher, windows, 0, exact=True)
    assert torch.equal(rng0, rng3), "the micro-batches drew the same random numbers as the whole batch"
    assert_order_close(g3, g0, g64, f"{name}: the micro-batched gradients")
    assert_order_close(loss3, loss0, loss64, f"{name}: the micro-batched loss and its terms")
    # the weights: each float32 step from its own gradient, as AdamW's first step moves it, up to the float32
    # rounding of the update (m / (sqrt(v) + eps) times lr, then added: a few roundings of |w| + lr, 8 allowed)
    for k in w0:
        gap = adamw_first_step_gap(g3[k], g0[k], group)
        slack = 8 * UNIT_ROUNDOFF_32 * (w0[k].double().abs() + group["lr"])
        excess = ((w3[k] - w0[k]).double().abs() - gap - slack).max()
        assert excess <= 0, f"{name}: weight {k} is {float(excess):.2e} beyond AdamW's step from its gradient"


def test_bf16_precision_trains_close_to_fp32_and_a_bad_precision_is_refused(cfg, data_dir, tmp_path):
    for precision in ("fp32", "bf16"):
        run("lewm", cfg, data_dir, tmp_path / precision, steps=4, log_every=2, checkpoint_every=2,
            precision=precision)
    rows32, rows16 = (losses(tmp_path / p / "lewm.csv") for p in ("fp32", "bf16"))
    assert rows16 != rows32, "bf16 autocast changes the arithmetic (in some logged loss or term, at the log's digits)"
    first32, first16 = rows32[0][1], rows16[0][1]
    assert first16 == pytest.approx(first32, rel=0.05), "but not the loss beyond bf16's precision"
    with pytest.raises(TrainingError, match="train.precision must be one of"):
        run("lewm", cfg, data_dir, tmp_path / "bad", steps=2, precision="fp8")


def test_out_of_memory_in_training_names_the_setting_to_lower(cfg, data_dir, tmp_path, monkeypatch):
    import flowmo.train as tr

    def oom(*args, **kwargs):
        raise torch.OutOfMemoryError("CUDA out of memory. Tried to allocate 20.00 GiB")

    monkeypatch.setattr(tr, "train_step", oom)
    with pytest.raises(TrainingError, match=r"flowmo: out of memory at training step 0 with micro-batches of 4 "
                                            r"windows on cpu; set train.micro_batch lower"):
        run("flowmo", cfg, data_dir, tmp_path, steps=2, micro_batch=4)


def test_learning_rate_warms_up_then_follows_its_cosine_to_a_tenth():
    tc = {"lr": 1e-3, "warmup": 10, "decay": "cosine", "steps": 111}
    lrs = np.array([lr_at(k, tc) for k in range(111)])
    np.testing.assert_allclose(lrs[:10], 1e-3 * np.arange(1, 11) / 10)  # linear, reaching lr at step 9
    assert lrs[10] == pytest.approx(1e-3) and lrs[-1] == pytest.approx(1e-4)
    assert np.all(np.diff(lrs[10:]) < 0), "the cosine decays monotonically"
    assert lrs[60] == pytest.approx(0.55e-3, rel=1e-3), "half way down the cosine: the mean of lr and lr / 10"
    assert {lr_at(k, {**tc, "warmup": 0, "decay": "none"}) for k in range(111)} == {1e-3}, "constant, exactly"


def test_training_is_deterministic(cfg, data_dir, tmp_path):
    run("rssm", cfg, data_dir, tmp_path / "a")
    run("rssm", cfg, data_dir, tmp_path / "b")
    assert (tmp_path / "a/rssm.pt").read_bytes() == (tmp_path / "b/rssm.pt").read_bytes()
    la, lb = losses(tmp_path / "a/rssm.csv"), losses(tmp_path / "b/rssm.csv")
    assert la == lb


def test_a_longer_runs_model_at_n_steps_is_the_n_step_run_under_a_constant_rate(cfg, data_dir, tmp_path):
    """What the recipe study's snapshots rely on (studies/recipe/train_recipes.py): with no warm-up and no decay
    the first n steps of a longer run are the n-step run, and ``model_record`` writes it as that run does."""
    from flowmo.checkpoints import fingerprint, save
    from flowmo.data import load_dataset
    from flowmo.train import model_record

    short = copy.deepcopy(cfg)
    short["train"].update(steps=4, warmup=0, decay="none")
    long = copy.deepcopy(short)
    long["train"]["steps"] = 8
    manifest = load_dataset(data_dir).manifest

    def snapshot(done, net):
        if done == 4:
            save(model_record(net, "lewm", short, fingerprint("lewm", short, manifest), "cpu"), tmp_path / "s4.pt")

    (tmp_path / "a").mkdir()
    train("lewm", long, data_dir, tmp_path / "a/lewm.pt", tmp_path / "a/lewm.csv", tmp_path / "a/ckpt",
          log=lambda m: None, every=4, on_step=snapshot)
    run("lewm", short, data_dir, tmp_path / "b")
    assert (tmp_path / "s4.pt").read_bytes() == (tmp_path / "b/lewm.pt").read_bytes()
    assert (tmp_path / "a/lewm.pt").read_bytes() != (tmp_path / "b/lewm.pt").read_bytes()


@pytest.mark.pipeline
def test_resume_after_kill_equals_uninterrupted(cfg, data_dir, tmp_path):
    c = copy.deepcopy(cfg)
    c["train"].update(steps=60, batch=4, checkpoint_every=4, log_every=2)
    ref = tmp_path / "ref"
    run("rssm", c, data_dir, ref, **c["train"])
    out = tmp_path / "killed"
    out.mkdir()
    profile = tmp_path / "profile.yaml"
    profile.write_text(yaml.safe_dump(c))
    cmd = [sys.executable, "-m", "flowmo", "train", "--model", "rssm", "--in", f"data={data_dir}",
           "--out", f"model_file={out / 'rssm.pt'}", "--out", f"metrics={out / 'rssm.csv'}",
           "--out", f"checkpoints={out / 'ckpt'}", "--threads", str(torch.get_num_threads()),
           "--configfile", str(profile)]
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
        load_model(good, "flowmo", cfg)
    other = copy.deepcopy(cfg)
    other["models"]["lewm"]["latent"] = 64
    with pytest.raises(CheckpointError, match="architecture"):
        load_model(good, "lewm", other)
    for section, key, value, what in (("render", "size", cfg["render"]["size"] * 2, "image size"),
                                      ("windows", "horizon", cfg["windows"]["horizon"] - 1, "horizon")):
        other = copy.deepcopy(cfg)
        other[section][key] = value
        with pytest.raises(CheckpointError, match=f"made with {what} {cfg[section][key]}, but the config says {value}"):
            load_model(good, "lewm", other)
    other = copy.deepcopy(cfg)
    other["render"]["hull_scale"] = 2.5  # the same image size, the hull drawn otherwise: other frames
    with pytest.raises(CheckpointError, match="made with the hull drawn at scale .*, but the config says 2.5"):
        load_model(good, "lewm", other)
    bad = tmp_path / "truncated.pt"
    bad.write_bytes(good.read_bytes()[: good.stat().st_size // 2])
    with pytest.raises(CheckpointError, match="truncated.pt: unreadable or corrupt"):
        load_model(bad, "lewm", cfg)
    pickled = tmp_path / "pickled.pt"
    torch.save({"format": "flowmo-model", "version": 2, "payload": object()}, pickled)
    with pytest.raises(CheckpointError, match="corrupt"):
        load_model(pickled, "lewm", cfg)  # weights_only=True refuses arbitrary objects
    with pytest.raises(CheckpointError, match="missing"):
        load_model(tmp_path / "nothing.pt", "lewm", cfg)


def test_tampered_resume_checkpoint_is_refused(cfg, data_dir, tmp_path):
    c = copy.deepcopy(cfg)
    ckdir = tmp_path / "ckpt"
    import flowmo.train as tr

    real = tr.train
    with pytest.raises(KeyboardInterrupt):
        orig_save = tr.save

        def save_then_stop(obj, path):
            orig_save(obj, path)
            if obj["format"] == tr.CKPT_FORMAT:
                raise KeyboardInterrupt

        tr.save = save_then_stop
        try:
            real("flowmo", c, data_dir, tmp_path / "m.pt", tmp_path / "m.csv", ckdir, log=lambda m: None)
        finally:
            tr.save = orig_save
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


def test_the_position_scale_weighs_only_position_errors_by_its_inverse_square():
    g = torch.Generator().manual_seed(0)
    pred, target = torch.rand(3, 6, 4, generator=g), torch.rand(3, 6, 4, generator=g)
    w = {"position": 1.0, "heading": 2.0, "position_scale": 10.0}
    base = pose_losses(pred, target, w)
    pos_only = torch.cat([pred[..., :2], target[..., 2:]], -1)  # heading exact: only position errors remain
    head_only = torch.cat([target[..., :2], pred[..., 2:]], -1)
    for scale in (10.0, 2.887, 5.0):
        k = (10.0 / scale) ** 2
        ws = {**w, "position_scale": scale}
        for key in ("rollout", "current", "delta"):
            assert pose_losses(pos_only, target, ws)[key] == pytest.approx(k * pose_losses(pos_only, target, w)[key])
            assert pose_losses(head_only, target, ws)[key] == pytest.approx(pose_losses(head_only, target, w)[key])
    err = pred - target
    assert torch.equal(base["current"], err[:, 0].pow(2).sum(-1).mean()), \
        "10 m (the workspace's side) is the loss on the stored targets, bitwise"
