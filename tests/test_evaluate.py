"""Prediction metrics, context ablation and probes (flowmo.evaluate, flowmo.probes)."""

import copy

import numpy as np
import pytest
import torch
from conftest import profile

from flowmo.data import load_dataset
from flowmo.evaluate import (
    ablation,
    bootstrap,
    derangement,
    eval_windows,
    evaluate_model,
    heading_error,
    position_error,
)
from flowmo.names import PROBE_TARGETS
from flowmo.probes import fit_probe, run_probes
from flowmo.stats import boot_r2, episode_draws, percentile_interval, r2


@pytest.fixture(scope="module")
def cfg():
    return profile("test")


@pytest.fixture(scope="module")
def setup(workdir):
    """The test profile's datasets and two of its trained models, from the workflow run the suite shares."""
    res = workdir / "results"
    return {s: res / "data" / s for s in ("train", "test")}, {m: res / "models" / f"{m}.pt" for m in ("flowmo", "lewm")}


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

    def score(target):
        return r2(target[200:], fit_probe(x[:200], target[:200], x[200:], alphas))

    assert score(y) > 0.95
    noise = rng.standard_normal((400, 2))
    assert abs(score(noise)) < 0.05
    half = x[:, :1] + rng.standard_normal((400, 1))  # signal and noise of equal variance: R^2 = 1/2
    assert 0.35 < score(half) < 0.65


def test_the_flow_family_probe_decodes_a_planted_family_code_and_not_noise():
    """The family indicators as a probe target: features that carry the family (its code in a few directions,
    plus noise) decode it; noise does not; a family absent from either half is left out, not scored."""
    from flowmo.probes import informative_columns

    rng = np.random.default_rng(3)
    episodes = np.repeat(np.arange(80), 5)
    family = np.repeat(rng.choice([0, 1, 2, 4, 7], size=80), 5)  # families 3, 5, 6, 8, 9 never occur
    family[episodes % 2 == 1] = np.where(family[episodes % 2 == 1] == 7, 0, family[episodes % 2 == 1])  # 7: fit only
    y = (family[:, None] == np.arange(10)[None, :]).astype(float)
    fit = episodes % 2 == 0
    cols = informative_columns(y, fit)
    assert list(cols) == [0, 1, 2, 4], "every family present in both halves, and only those"
    y = y[:, cols]
    alphas = np.logspace(-2, 5, 15)
    code = y @ rng.standard_normal((4, 6)) + 0.1 * rng.standard_normal((400, 6))
    carried = np.concatenate([code, rng.standard_normal((400, 10))], axis=1)
    assert r2(y[~fit], fit_probe(carried[fit], y[fit], carried[~fit], alphas)) > 0.7
    noise = rng.standard_normal((400, 16))
    y_hat = fit_probe(noise[fit], y[fit], noise[~fit], alphas)
    assert r2(y[~fit], y_hat) < 0.1
    # a resample that drew no episode of a family: that column has no R^2 there, the others' mean stands
    draws = np.zeros((1, int((~fit).sum())))
    keep = family[~fit] != 4
    draws[0, keep] = 1.0
    got = boot_r2(y[~fit], y_hat, draws)
    assert np.isfinite(got).all()
    per_column = [r2(y[~fit][keep][:, [k]], y_hat[keep][:, [k]]) for k in range(3)]
    np.testing.assert_allclose(got[0], np.mean(per_column), rtol=1e-9)


def test_r2_bootstrap_interval_covers_the_planted_value_and_matches_the_plain_r2():
    rng = np.random.default_rng(1)
    episodes = np.repeat(np.arange(60), 10)
    y = rng.standard_normal((600, 2))
    y_hat = y * np.sqrt(0.5) + rng.standard_normal((600, 2)) * 0.5  # R^2 = 1 - E(y - y_hat)^2 = about 0.66
    w = episode_draws(episodes, 400, 0, "r2")
    ones = boot_r2(y, y_hat, np.ones((1, 600)))
    assert ones[0] == pytest.approx(r2(y, y_hat)) and r2(y, y_hat) == pytest.approx(
        __import__("sklearn.metrics").metrics.r2_score(y, y_hat))
    lo, hi = percentile_interval(boot_r2(y, y_hat, w))
    assert lo < r2(y, y_hat) < hi and 0.55 < lo and hi < 0.77 and hi - lo > 0.02


def test_evaluation_windows_come_from_the_test_split(cfg, setup):
    data, _ = setup
    with pytest.raises(ValueError, match="test split"):
        eval_windows(load_dataset(data["train"]), cfg)
    w = eval_windows(load_dataset(data["test"]), cfg)
    assert len(w) == cfg["eval"]["windows"] and np.array_equal(w, eval_windows(load_dataset(data["test"]), cfg))


def test_evaluation_is_deterministic(cfg, setup, tmp_path):
    data, models = setup
    from flowmo.evaluate import read_errors

    a = evaluate_model("lewm", cfg, models["lewm"], data["test"], tmp_path / "a.csv", tmp_path / "a.npz",
                       log=lambda m: None)
    b = evaluate_model("lewm", cfg, models["lewm"], data["test"], tmp_path / "b.csv", tmp_path / "b.npz",
                       log=lambda m: None)
    assert a.read_bytes() == b.read_bytes()
    assert (tmp_path / "a.npz").read_bytes() == (tmp_path / "b.npz").read_bytes()
    err = read_errors(tmp_path / "a.npz", ["lewm"])  # the CSV's means are the windows' mean errors
    means = {(r.split(",")[1], r.split(",")[2]): float(r.split(",")[3]) for r in a.read_text().splitlines()[1:]}
    assert means[("20", "position")] == pytest.approx(err["lewm/position"][:, 19].mean(), abs=1e-6)
    assert len(err["episode"]) == cfg["eval"]["windows"]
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


class _WindowIds:
    """A batcher that hands the model each window's row number in place of its frames (targets stay real)."""

    def __init__(self, batcher, windows):
        self.inner, self.row = batcher, {tuple(w): i for i, w in enumerate(windows.tolist())}

    def batch(self, windows, offsets):
        b = self.inner.batch(windows, offsets)
        b["frames"] = torch.tensor([self.row[tuple(w)] for w in windows.tolist()])
        return b


class _PlantedContext:
    """A FlowMo-WM stand-in whose context c_t is the window's true pose trajectory: with its own context it
    predicts exactly; with c_t = 0 it predicts the origin; with another window's, that window's poses."""

    offsets = (0,)

    def __init__(self, targets):
        self.targets = torch.as_tensor(targets, dtype=torch.float32)

    def encode(self, frames, index, hist_actions):
        c = self.targets[frames].flatten(1)
        return torch.zeros(len(c), 1), c

    def rollout(self, state, fut_actions, context="inferred"):
        z, c = state
        c = torch.zeros_like(c) if context == "zero" else c
        return c.view(len(c), -1, 4), {}


def test_context_ablation_on_planted_context_gives_the_known_errors(cfg, setup):
    from flowmo.evaluate import context_ablation
    from flowmo.windows import WindowBatcher

    ds = load_dataset(setup[0]["test"])
    windows = eval_windows(ds, cfg)
    batcher = WindowBatcher(ds, cfg["windows"]["horizon"], cfg["render"]["size"])
    target = batcher.batch(windows, (0,))["target"].double().numpy()  # (N, H+1, 4)
    rows, errors = context_ablation(_PlantedContext(target), _WindowIds(batcher, windows), windows, cfg,
                                    log=lambda m: None)
    got = {(r[0], r[1], r[2]): float(r[3]) for r in rows}
    perm = derangement(len(windows), cfg["seed"])
    expect = {"inferred": np.zeros(target.shape[:2]),
              "zero": np.linalg.norm(target[..., :2], axis=-1) * 10,
              "shuffled": np.linalg.norm(target[..., :2] - target[perm][..., :2], axis=-1) * 10}
    for context, err in expect.items():
        for h in range(1, cfg["windows"]["horizon"] + 1):
            assert got[(context, h, "position")] == pytest.approx(err[:, h].mean(), abs=2e-6), (context, h)
        np.testing.assert_allclose(errors[f"{context}/position"], err[:, 1:], atol=2e-5)  # window by window
    assert got[("inferred", 1, "heading")] == pytest.approx(0.0, abs=1e-6)


def test_a_perfect_predictor_scores_zero_at_every_horizon(cfg, setup):
    """The targets of horizon h are the states h steps after the window's time: the horizons line up."""
    from flowmo.evaluate import metric_rows, window_errors
    from flowmo.windows import WindowBatcher, pose_targets

    ds = load_dataset(setup[0]["test"])
    windows = eval_windows(ds, cfg)
    H = cfg["windows"]["horizon"]
    target = WindowBatcher(ds, H, cfg["render"]["size"]).batch(windows, (0,))["target"].double().numpy()
    ep, t = windows[:, 0], windows[:, 1]
    perfect = pose_targets(ds["states"][ep[:, None], t[:, None] + np.arange(H + 1)])  # straight from the states
    rows = metric_rows("perfect", window_errors("perfect", perfect, target), ep, cfg, "perfect")
    assert len(rows) == 2 * H and {r[1] for r in rows} == set(range(1, H + 1))
    assert all(float(r[3]) < 1e-5 for r in rows), [r for r in rows if float(r[3]) >= 1e-5][:3]
    late = pose_targets(ds["states"][ep[:, None], t[:, None] + np.arange(1, H + 2)])  # one step off
    assert all(float(r[3]) > 0 for r in metric_rows("late", window_errors("late", late, target), ep, cfg,
                                                                     "late") if r[2] == "position")


def test_probe_targets_are_the_simulators_values(cfg, setup):
    from flowmo.probes import probe_targets
    from flowmo.sim.episodes import sample_episode

    ds = load_dataset(setup[0]["test"])
    windows = eval_windows(ds, cfg)[:40]
    targets = probe_targets(ds, windows)
    for i, (ep, t) in enumerate(windows):
        spec = sample_episode(cfg["seed"], "test", int(ep), cfg["sim"], cfg["data"])  # the episode, drawn anew
        x, y, _, u, v, r = ds["states"][ep, t, :6]
        np.testing.assert_allclose(targets["momentum"][i], [u, v, r])
        np.testing.assert_allclose(targets["local_flow"][i], spec.flow.velocity([x, y]), atol=1e-9)
        along = spec.flow.velocity(ds["states"][ep, :, :2])  # the flow at every state of the episode
        np.testing.assert_allclose(targets["drift"][i], along.mean(0), atol=1e-9)


def test_probe_table(cfg, setup, tmp_path):
    data, models = setup
    c = copy.deepcopy(cfg)
    out = run_probes(c, data["test"], tmp_path / "probes.csv", log=lambda m: None, **models)
    rows = [r.split(",") for r in out.read_text().splitlines()]
    assert rows[0] == ["model", "features", "target", "r2", "lo", "hi", "n_fit", "n_score"]
    # a percentile interval of a ratio need not hold its point estimate at 5 score episodes: ordered and finite
    assert all(np.isfinite([float(r[4]), float(r[5])]).all() and float(r[4]) <= float(r[5]) for r in rows[1:])
    feats = {(r[0], r[1]) for r in rows[1:]}
    assert feats == {("flowmo", "z"), ("flowmo", "c"), ("flowmo", "z+c"), ("lewm", "latent")}
    assert {"momentum", "local_flow", "drift"} <= {r[2] for r in rows[1:]} <= set(PROBE_TARGETS)
    assert all(int(r[6]) + int(r[7]) == cfg["eval"]["windows"] for r in rows[1:])


def test_the_flow_family_is_probed_exactly_where_a_family_varies_in_both_halves(cfg, setup, tmp_path, monkeypatch):
    """No family of the test profile's 10 test episodes is in both halves (fit: even episodes, score: odd), so
    the flow-family probe is skipped there. With the families relabelled so that two repeat in both halves, every
    model and feature set gets a flow-family row, scored on those two indicators."""
    import flowmo.probes as probes

    data, models = setup
    ds = load_dataset(data["test"])
    windows = eval_windows(ds, cfg)
    fit = windows[:, 0] % 2 == 0
    own = probes.probe_targets(ds, windows)["flow_family"]
    assert len(probes.informative_columns(own, fit)) == 0
    out = run_probes(copy.deepcopy(cfg), data["test"], tmp_path / "own.csv", log=lambda m: None, **models)
    assert "flow_family" not in out.read_text()

    original = probes.probe_targets

    def relabelled(ds, windows):
        targets = original(ds, windows)
        two = (windows[:, 0] % 4) // 2  # episodes 0, 1 | 2, 3 | ...: both families in both halves
        targets["flow_family"] = (two[:, None] == np.arange(10)[None, :]).astype(np.float64)
        return targets

    monkeypatch.setattr(probes, "probe_targets", relabelled)
    out = run_probes(copy.deepcopy(cfg), data["test"], tmp_path / "two.csv", log=lambda m: None, **models)
    rows = [r.split(",") for r in out.read_text().splitlines()[1:] if ",flow_family," in r]
    assert {(r[0], r[1]) for r in rows} == {("flowmo", "z"), ("flowmo", "c"), ("flowmo", "z+c"), ("lewm", "latent")}
    assert all(np.isfinite([float(x) for x in r[3:6]]).all() and float(r[4]) <= float(r[5]) for r in rows)
