"""Prediction metrics, context ablation and probes (flowmo.evaluate, flowmo.probes)."""

import copy

import numpy as np
import pytest

from flowmo.config import REPO_ROOT, load
from flowmo.data import generate_dataset, load_dataset
from flowmo.evaluate import (
    ablation,
    bootstrap,
    derangement,
    eval_windows,
    evaluate_model,
    heading_error,
    position_error,
)
from flowmo.probes import fit_probe, run_probes
from flowmo.train import train


@pytest.fixture(scope="module")
def cfg():
    return load([REPO_ROOT / "config/config.yaml", REPO_ROOT / "config/test.yaml"])


@pytest.fixture(scope="module")
def setup(cfg, tmp_path_factory):
    root = tmp_path_factory.mktemp("eval")
    data = {s: generate_dataset(cfg, s, root / s, log=lambda m: None) for s in ("train", "test")}
    models = {}
    for m in ("flowmo", "lewm"):
        train(m, cfg, data["train"], root / f"{m}.pt", root / f"{m}.csv", root / "ckpt", log=lambda x: None)
        models[m] = root / f"{m}.pt"
    return data, models


def pose(x, y, psi, scale=1.0):
    return np.array([x / 10, y / 10, scale * np.cos(psi), scale * np.sin(psi)])


def test_metrics_against_hand_computed_cases():
    p, t = pose(3.0, 4.0, np.deg2rad(179)), pose(6.0, 8.0, np.deg2rad(-179))
    assert position_error(p, t) == pytest.approx(5.0)  # a 3-4-5 triangle, in workspace units
    assert heading_error(p, t) == pytest.approx(np.deg2rad(2.0)), "wraps around +-pi"
    assert heading_error(pose(0, 0, 0.3, scale=2.5), pose(0, 0, 0.1)) == pytest.approx(0.2), "(cos, sin) normalized"
    assert heading_error(pose(0, 0, 0.0), pose(0, 0, np.pi)) == pytest.approx(np.pi)
    batch = np.stack([p, t])
    np.testing.assert_allclose(position_error(batch, batch[::-1]), [5.0, 5.0])


def test_derangement_has_no_fixed_point():
    for n in (2, 3, 17, 500):
        d = derangement(n, 4)
        assert sorted(d.tolist()) == list(range(n)) and np.all(d != np.arange(n))
        assert np.array_equal(d, derangement(n, 4))
    with pytest.raises(ValueError):
        derangement(1, 0)


def test_bootstrap_over_episodes():
    values = np.repeat([[1.0], [3.0]], [30, 10], axis=0)
    episodes = np.repeat([0, 1], [30, 10])
    mean, lo, hi = bootstrap(values, episodes, 500, 0, "x")
    assert mean[0] == pytest.approx(1.5)
    assert lo[0] <= mean[0] <= hi[0] and lo[0] >= 1.0 and hi[0] <= 3.0
    const_mean, const_lo, const_hi = bootstrap(np.full((20, 3), 2.0), np.arange(20) % 4, 200, 0, "x")
    np.testing.assert_allclose([const_mean, const_lo, const_hi], 2.0)
    again = bootstrap(values, episodes, 500, 0, "x")
    assert all(np.array_equal(a, b) for a, b in zip((mean, lo, hi), again))


def test_probes_recover_a_planted_signal_and_not_noise():
    rng = np.random.default_rng(0)
    x = rng.standard_normal((400, 30))
    y = x[:, :3] @ rng.standard_normal((3, 2)) + 0.05 * rng.standard_normal((400, 2))
    alphas = np.logspace(-2, 5, 15)
    assert fit_probe(x[:200], y[:200], x[200:], y[200:], alphas) > 0.95
    noise = rng.standard_normal((400, 2))
    assert abs(fit_probe(x[:200], noise[:200], x[200:], noise[200:], alphas)) < 0.05


def test_evaluation_windows_come_from_the_test_split(cfg, setup):
    data, _ = setup
    with pytest.raises(ValueError, match="test split"):
        eval_windows(load_dataset(data["train"]), cfg)
    w = eval_windows(load_dataset(data["test"]), cfg)
    assert len(w) == cfg["eval"]["windows"] and np.array_equal(w, eval_windows(load_dataset(data["test"]), cfg))


def test_evaluation_is_deterministic(cfg, setup, tmp_path):
    data, models = setup
    a = evaluate_model("lewm", cfg, models["lewm"], data["test"], tmp_path / "a.csv", log=lambda m: None)
    b = evaluate_model("lewm", cfg, models["lewm"], data["test"], tmp_path / "b.csv", log=lambda m: None)
    assert a.read_bytes() == b.read_bytes()
    rows = a.read_text().splitlines()
    assert rows[0] == "model,h,metric,mean,lo,hi" and len(rows) == 1 + 2 * cfg["windows"]["horizon"]
    for r in rows[1:]:
        _, _, _, mean, lo, hi = r.split(",")
        assert float(lo) <= float(mean) <= float(hi)


def test_ablation_contexts(cfg, setup, tmp_path):
    data, models = setup
    out = ablation(cfg, models["flowmo"], data["test"], tmp_path / "ab.csv", log=lambda m: None)
    rows = [r.split(",") for r in out.read_text().splitlines()[1:]]
    by = {(r[0], int(r[1]), r[2]): float(r[3]) for r in rows}
    H = cfg["windows"]["horizon"]
    assert {r[0] for r in rows} == {"inferred", "zero", "shuffled"}
    assert any(by[("shuffled", h, "position")] != by[("inferred", h, "position")] for h in range(1, H + 1))
    assert any(by[("zero", h, "position")] != by[("inferred", h, "position")] for h in range(1, H + 1))
    with pytest.raises(Exception, match="holds model 'lewm'"):
        ablation(cfg, models["lewm"], data["test"], tmp_path / "x.csv", log=lambda m: None)


def test_probe_table(cfg, setup, tmp_path):
    data, models = setup
    c = copy.deepcopy(cfg)
    out = run_probes(c, models, data["test"], tmp_path / "probes.csv", log=lambda m: None)
    rows = [r.split(",") for r in out.read_text().splitlines()]
    assert rows[0] == ["model", "features", "target", "r2", "n_fit", "n_score"]
    feats = {(r[0], r[1]) for r in rows[1:]}
    assert feats == {("flowmo", "z"), ("flowmo", "c"), ("flowmo", "z+c"), ("lewm", "latent")}
    assert {r[2] for r in rows[1:]} == {"momentum", "local_flow", "drift"}
    assert all(int(r[4]) + int(r[5]) == cfg["eval"]["windows"] for r in rows[1:])
