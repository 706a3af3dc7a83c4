"""The probes' ridge penalty (flowmo.probes.ridge_probe, run_probes): cross-validation grouped by episode within the
fit half, a grid whose edges are checked, the penalty in the log. On planted data only: no workflow run."""

import copy

import numpy as np
import pytest
from conftest import profile
from sklearn.linear_model import RidgeCV
from sklearn.pipeline import make_pipeline
from sklearn.preprocessing import StandardScaler

import flowmo.probes as probes
from flowmo.evaluate import EvaluationError
from flowmo.probes import PROBE_FOLDS, PenaltyAtEdge, fit_probe, ridge_probe, run_probes
from flowmo.stats import r2


def grid():
    """The default profile's penalty grid."""
    lo, hi, n = profile("default")["eval"]["probe_alphas"]
    return np.logspace(lo, hi, int(n))


def correlated_episodes(rng, n_episodes=80, per=25, p=60):
    """Windows whose features are nearly their episode's (a per-episode vector plus a little jitter) and whose target
    is a weak linear signal plus noise shared by the episode's windows: within an episode the windows are near
    copies, across episodes the noise is independent."""
    ep = np.repeat(np.arange(n_episodes), per)
    x = rng.standard_normal((n_episodes, p))[ep] + 0.05 * rng.standard_normal((len(ep), p))
    y = x @ (0.05 * rng.standard_normal((p, 1))) + rng.standard_normal((n_episodes, 1))[ep]
    return x, y, ep


def planted_prior(rng, n, p, tau, sigma, spread=0.0):
    """Unit-variance features whose correlation eigenvalues span ``spread`` decades, a target with coefficients
    drawn N(0, tau^2) and noise sigma: the penalty that predicts best is sigma^2 / tau^2 (the posterior mean)."""
    q, _ = np.linalg.qr(rng.standard_normal((p, p)))
    x = (rng.standard_normal((n, p)) * np.sqrt(np.logspace(-spread, 0, p))) @ q.T
    x /= x.std(axis=0)
    return x, x @ (tau * rng.standard_normal((p, 1))) + sigma * rng.standard_normal((n, 1))


def halves(n, per=5):
    """Episodes of ``per`` rows, the fit half the even ones (as ``run_probes``)."""
    ep = np.arange(n) // per
    return ep, ep % 2 == 0


def test_grouped_cv_picks_a_larger_penalty_than_leave_one_out_on_correlated_windows():
    """Leave-one-out predicts each window from its episode's near copies, whose noise it shares, so it rewards
    fitting the noise: a small penalty. Grouped by episode, the held-out noise is independent of the fit: a large
    one, and the better held-out R^2 on new episodes."""
    alphas = grid()
    for seed in range(3):
        x, y, ep = correlated_episodes(np.random.default_rng(seed))
        fit = ep % 2 == 0
        grouped = ridge_probe(x[fit], y[fit], x[~fit], alphas, ep[fit])
        loo = make_pipeline(StandardScaler(), RidgeCV(alphas=alphas)).fit(x[fit], y[fit])
        assert grouped.alpha >= 100 * loo[-1].alpha_, (seed, grouped.alpha, loo[-1].alpha_)
        assert r2(y[~fit], grouped.y_hat) > r2(y[~fit], loo.predict(x[~fit])) + 0.5
        assert r2(y[~fit], grouped.y_hat) > -0.25  # leave-one-out's is near -1 and below


@pytest.mark.parametrize("case, args, best", [
    ("large", (2000, 100, 0.05, 1.0, 0.0), 400.0),  # weak dense signal in noise
    ("small", (1000, 40, 1.0, 0.1, 8.0), 0.01),  # strong signal on nearly collinear features
])
def test_the_penalty_a_planted_signal_needs_is_chosen_inside_the_grid(case, args, best):
    alphas = grid()
    for seed in range(3):
        x, y = planted_prior(np.random.default_rng(seed), *args)
        ep, fit = halves(len(x))
        got = ridge_probe(x[fit], y[fit], x[~fit], alphas, ep[fit])
        assert 0 < got.index < len(alphas) - 1 and not got.edge, (case, seed, got.alpha)
        assert abs(np.log10(got.alpha / best)) <= 1.0, (case, seed, got.alpha)
        assert got.alpha == alphas[got.index] and got.cv_error[got.index] == got.cv_error.min()


def test_a_penalty_at_an_edge_where_the_error_still_changes_is_refused_and_a_flat_edge_is_flagged():
    rng = np.random.default_rng(0)
    x, y = planted_prior(rng, 2000, 100, 0.05, 1.0)
    ep, fit = halves(len(x))
    with pytest.raises(PenaltyAtEdge, match=r"flowmo z -> momentum: .* at the high edge .* widen the grid"):
        ridge_probe(x[fit], y[fit], x[~fit], np.logspace(-4, 1, 11), ep[fit], label="flowmo z -> momentum")
    x, y = planted_prior(rng, 1000, 40, 1.0, 0.1, 8.0)
    with pytest.raises(PenaltyAtEdge, match=r"at the low edge .* downward"):
        ridge_probe(x[fit[:1000]], y[fit[:1000]], x[~fit[:1000]], np.logspace(1, 6, 11), ep[:1000][fit[:1000]])
    # no signal: a large penalty, often the top of the grid, where the error has fallen to the fit half's mean
    # and stays there: flagged, not refused
    edges = []
    for seed in range(10):
        noise_rng = np.random.default_rng(seed)
        x_noise, noise = noise_rng.standard_normal((1000, 5)), noise_rng.standard_normal((1000, 1))
        got = ridge_probe(x_noise[fit[:1000]], noise[fit[:1000]], x_noise[~fit[:1000]], grid(), ep[:1000][fit[:1000]])
        assert got.alpha >= 100 and abs(r2(noise[~fit[:1000]], got.y_hat)) < 0.03
        assert got.edge == ("high" if got.index == len(grid()) - 1 else "")
        edges.append(got.edge)
    assert "high" in edges
    # an exact linear target: least squares is best, the bottom of the grid is least squares already
    exact = x[:, :3] @ np.ones((3, 1))
    got = ridge_probe(x[fit[:1000]], exact[fit[:1000]], x[~fit[:1000]], grid(), ep[:1000][fit[:1000]])
    assert got.edge == "low" and r2(exact[~fit[:1000]], got.y_hat) > 0.999


def test_fewer_fit_episodes_than_folds_is_refused():
    rng = np.random.default_rng(1)
    x, y = rng.standard_normal((40, 3)), rng.standard_normal((40, 1))
    ep = np.arange(40) % (PROBE_FOLDS - 1)
    with pytest.raises(EvaluationError, match=rf"{PROBE_FOLDS - 1} episodes, fewer than the {PROBE_FOLDS} folds"):
        ridge_probe(x, y, x, grid(), ep)
    with pytest.raises(EvaluationError, match="groups for 40 fit rows"):
        ridge_probe(x, y, x, grid(), ep[:-1])


def test_the_probe_is_deterministic_and_fit_probe_is_its_predictions():
    x, y, ep = correlated_episodes(np.random.default_rng(2), n_episodes=30)
    fit = ep % 2 == 0
    a = ridge_probe(x[fit], y[fit], x[~fit], grid(), ep[fit])
    b = ridge_probe(x[fit].copy(), y[fit].copy(), x[~fit].copy(), grid(), ep[fit].copy())
    assert a.y_hat.tobytes() == b.y_hat.tobytes() and a.cv_error.tobytes() == b.cv_error.tobytes()
    assert a.alpha == b.alpha
    assert fit_probe(x[fit], y[fit], x[~fit], grid(), ep[fit]).tobytes() == a.y_hat.tobytes()


# ---- run_probes on a planted test split (the dataset, the models and their encoding stand in) -----------------

N_EPISODES, T = 24, 40


def planted_split(rng):
    ds = {"states": rng.standard_normal((N_EPISODES, T, 6)), "local_flow": rng.standard_normal((N_EPISODES, T, 2)),
          "drift": rng.standard_normal((N_EPISODES, 3)), "flow_family": np.arange(N_EPISODES) % 3}
    windows = np.array([(e, t) for e in range(N_EPISODES) for t in range(0, T, 4)])
    x = ds["states"][windows[:, 0], windows[:, 1], 3:6]
    feats = {"z": np.concatenate([x + 0.3 * rng.standard_normal(x.shape), rng.standard_normal((len(x), 20))], 1),
             "c": rng.standard_normal((len(x), 8))}
    return ds, windows, feats


@pytest.fixture
def planted_run(monkeypatch):
    ds, windows, feats = planted_split(np.random.default_rng(5))
    monkeypatch.setattr(probes, "eval_setup", lambda cfg, data: (ds, None, windows))
    monkeypatch.setattr(probes, "eval_model", lambda cfg, name, path, batcher: name)
    monkeypatch.setattr(probes, "encode_all", lambda net, batcher, w, batch, stage: (None,))
    monkeypatch.setattr(probes, "features", lambda net, state: feats)
    cfg = copy.deepcopy(profile("default"))
    cfg["eval"]["bootstrap"] = 50
    return cfg, windows


def test_run_probes_logs_every_probes_penalty_and_writes_the_same_bytes_twice(planted_run, tmp_path):
    cfg, _ = planted_run
    lines: list[str] = []
    out = run_probes(cfg, None, tmp_path / "a.csv", log=lines.append, flowmo="f.pt")
    again = run_probes(cfg, None, tmp_path / "b.csv", log=lambda m: None, flowmo="f.pt")
    assert out.read_bytes() == again.read_bytes()
    header, *rows = out.read_text().splitlines()
    assert header == ",".join(probes.COLUMNS)  # the table's columns as its readers expect them
    assert lines[0].startswith(f"probe penalties: logspace(-4, 8, 25), chosen by {PROBE_FOLDS}-fold")
    scored = [m for m in lines if " R^2 " in m]
    assert len(scored) == len(rows) and all(", penalty " in m for m in scored)
    momentum = next(m for m in scored if m.startswith("flowmo z ") and "-> momentum" in m)
    assert "edge" not in momentum and float(momentum.split("R^2 ")[1].split()[0]) > 0.5
    # the noise features decode nothing: their penalty sits at the top of the grid, flagged, where it is flat
    flagged = [m for m in lines if m.startswith("WARNING probes: flowmo c -> ")]
    assert flagged and all("high edge of eval.probe_alphas" in m for m in flagged)


def test_run_probes_names_the_probe_whose_penalty_is_at_a_live_edge_and_refuses_too_few_episodes(planted_run,
                                                                                                  tmp_path,
                                                                                                  monkeypatch):
    cfg, windows = planted_run
    cfg["eval"]["probe_alphas"] = [2, 4, 5]  # far above what momentum from z needs
    with pytest.raises(PenaltyAtEdge, match=r"probes: flowmo z -> momentum: .* low edge"):
        run_probes(cfg, None, tmp_path / "edge.csv", log=lambda m: None, flowmo="f.pt")
    few = windows[windows[:, 0] < 2 * (PROBE_FOLDS - 1)]  # PROBE_FOLDS - 1 even episodes
    ds = probes.eval_setup(cfg, None)[0]
    monkeypatch.setattr(probes, "eval_setup", lambda cfg, data: (ds, None, few))
    with pytest.raises(EvaluationError, match=rf"fit half holds the windows of {PROBE_FOLDS - 1} test episodes"):
        run_probes(cfg, None, tmp_path / "few.csv", log=lambda m: None, flowmo="f.pt")
