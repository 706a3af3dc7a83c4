"""Intervals (flowmo.stats) against published values."""

import numpy as np
import pytest

from flowmo.stats import boot_episode_mean, episode_resamples, percentile_interval, seed_draws, two_level, wilson


def test_wilson_interval_matches_its_closed_form_values():
    # Wilson (1927) intervals at 95 %: 0/10 -> [0, 0.2775], 5/10 -> [0.2366, 0.7634], 10/10 -> [0.7225, 1]
    lo, hi = wilson(np.array([0, 5, 10]), 10)
    np.testing.assert_allclose(lo, [0.0, 0.2366, 0.7225], atol=1e-4)
    np.testing.assert_allclose(hi, [0.2775, 0.7634, 1.0], atol=1e-4)
    lo, hi = wilson(1950, 2000)
    assert lo < 0.975 < hi and hi - lo == pytest.approx(0.0138, abs=5e-4), "narrow at the paper's 2,000 episodes"


# ---- flow sensitivity: the default profile's grid, 4 tasks x 10 families x 2 episodes (8 per family) ---------

TASKS, FAMILIES, EPISODES = 4, 10, 2
TASK = np.repeat(np.arange(TASKS), FAMILIES * EPISODES)
FAMILY = np.tile(np.repeat(np.arange(FAMILIES), EPISODES), TASKS)
CELL = TASK * FAMILIES + FAMILY


def _outcomes(rate, n_sets, rng):
    """(n_sets, N) 0/1 outcomes of independent episodes with success probability ``rate`` (N,) or scalar."""
    return (rng.random((n_sets, len(TASK))) < np.broadcast_to(rate, TASK.shape)).astype(np.float64)


def test_family_variance_is_unbiased_where_a_range_is_not():
    from flowmo.stats import family_variance

    rng = np.random.default_rng(0)
    for rate in (0.5, 0.95):  # no family effect: the true variance is 0 at any mean success
        x = _outcomes(rate, 4000, rng)
        v = family_variance(x, FAMILY, CELL)
        assert abs(v.mean()) < 3 * v.std() / np.sqrt(len(v)) + 1e-4, (rate, v.mean())
    p_f = np.where(FAMILY % 2 == 0, 0.8, 0.4)  # a real effect: variance of the true rates (ddof 1) 0.0444
    v = family_variance(_outcomes(p_f, 4000, rng), FAMILY, CELL)
    assert v.mean() == pytest.approx(np.var([0.8, 0.4] * 5, ddof=1), abs=3 * v.std() / np.sqrt(len(v)))
    # what the max - min range of failure % gives for a 50 % boat with no family effect: about 50 points
    x = _outcomes(0.5, 4000, rng)
    rates = np.stack([x[:, FAMILY == f].mean(axis=1) for f in range(FAMILIES)], axis=1)
    assert 40 < 100 * (rates.max(axis=1) - rates.min(axis=1)).mean() < 60
    assert family_variance(np.ones(len(TASK)), FAMILY, CELL) == 0.0, "a boat at 100 % has no family variance"


def test_boat_dispersion_test_passes_a_real_effect_and_rejects_noise_at_the_default_counts():
    """Planted at 8 episodes per family: a twin at 50 % and a triangle at 95 %, neither depending on the family
    (the range statistic gives the twin about 50 points more), must pass at most at the test's level; a twin
    whose families alternate 90 / 20 % must pass nearly always."""
    from flowmo.stats import boat_dispersion_test

    rng = np.random.default_rng(1)
    noise = [boat_dispersion_test(a, b, FAMILY, CELL, 400, rng)["p_greater"] < 0.025
             for a, b in zip(_outcomes(0.5, 150, rng), _outcomes(0.95, 150, rng))]
    assert np.mean(noise) <= 0.06, np.mean(noise)
    real = np.where(FAMILY % 2 == 0, 0.9, 0.2)
    power = [boat_dispersion_test(a, b, FAMILY, CELL, 400, rng)["p_greater"] < 0.025
             for a, b in zip(_outcomes(real, 100, rng), _outcomes(0.95, 100, rng))]
    assert np.mean(power) >= 0.9, np.mean(power)
    swapped = [boat_dispersion_test(b, a, FAMILY, CELL, 400, rng)["p_less"] < 0.025
               for a, b in zip(_outcomes(real, 50, rng), _outcomes(0.95, 50, rng))]
    assert np.mean(swapped) >= 0.9, "the other direction is significant the other way"
    with pytest.raises(ValueError, match="same grid"):
        boat_dispersion_test(np.ones(4), np.ones(5), FAMILY[:4], CELL[:4], 10, rng)


def test_family_effect_test_is_exact_under_its_null_and_finds_a_family_effect():
    """Families permuted within task: tasks of very different difficulty and no family effect still reject at
    about the level; a family effect is found."""
    from flowmo.stats import family_effect_test

    rng = np.random.default_rng(2)
    by_task = np.array([0.95, 0.7, 0.3, 0.1])[TASK]
    null = [family_effect_test(x, FAMILY, TASK, 400, rng)["p"] < 0.05 for x in _outcomes(by_task, 150, rng)]
    assert np.mean(null) <= 0.09, np.mean(null)
    real = np.where(FAMILY < 5, 0.9, 0.3)
    found = [family_effect_test(x, FAMILY, TASK, 400, rng)["p"] < 0.05 for x in _outcomes(real, 50, rng)]
    assert np.mean(found) >= 0.9, np.mean(found)


# ---- training seeds: the two-level bootstrap ------------------------------------------------------------------

def _seed_means(shifts, n_boot=2000):
    """A mean error over 96 episodes of 5 windows, for training seeds whose errors differ by ``shifts``: its
    two-level (point, 95 % interval)."""
    rng = np.random.default_rng(7)
    episodes = np.repeat(np.arange(96), 5)
    points, boots = [], []
    for s, shift in enumerate(shifts):
        x = 1.0 + shift + 0.2 * rng.standard_normal(len(episodes))
        draws, inv = episode_resamples(episodes, n_boot, 2026, ("test", "seed", s))
        points.append(x.mean())
        boots.append(boot_episode_mean(x, draws, inv))
    counts = seed_draws(len(shifts), n_boot, 2026, "test") if len(shifts) > 1 else None
    point, boot = two_level(points, boots, counts)
    return point, np.subtract(*percentile_interval(boot)[::-1])


def test_two_level_bootstrap_is_the_episode_bootstrap_for_one_seed_and_widens_when_seeds_disagree():
    rng = np.random.default_rng(0)
    boot = rng.standard_normal(50)
    point, same = two_level([0.3], [boot], None)
    assert point == 0.3 and np.array_equal(same, boot), "one seed: its own replicates, unchanged"
    _, one = _seed_means([0.0])
    _, agree = _seed_means([0.0, 0.0, 0.0])
    point, disagree = _seed_means([-0.15, 0.0, 0.15])
    assert point == pytest.approx(1.0, abs=0.03)
    # seeds that agree: about one seed's width (the outer level's spread of noisy seed means re-counts some of the
    # episodes' noise: conservative, never narrower than the data allow); seeds that disagree widen it far beyond
    # what the episodes alone say
    assert 0.5 * one < agree < 1.5 * one
    assert disagree > 5 * agree
    counts = seed_draws(3, 1000, 2026, "test")
    assert np.all(counts.sum(axis=1) == 3) and len(np.unique(counts, axis=0)) > 5, "seeds drawn with replacement"
    with pytest.raises(ValueError, match="seed draws"):
        two_level([0.1, 0.2], [boot, boot], None)
    nan = boot.copy()
    nan[0] = np.nan  # a replicate with no value in a seed that resample did not draw is no NaN
    _, b = two_level([0.1, 0.2], [nan, boot], np.tile([0.0, 2.0], (50, 1)))
    assert np.isfinite(b).all() and np.array_equal(b, boot)
