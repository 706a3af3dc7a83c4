"""Intervals and tests for the numbers that are compared (numpy only).

* ``wilson``: the Wilson score interval of a rate.
* ``episode_draws``: the resamples of a bootstrap over *episodes*: every resample draws the episodes with
  replacement, and an item (a window, a planning episode) counts as often as its episode was drawn.  One
  seeded draw matrix serves every statistic of the same items, so two models scored on the same windows
  are resampled identically: the bootstrap is paired.
* ``stratified_draws``: the same within strata (the planning grid's cells), paired across methods when the
  methods' items are listed in the same order.
* ``boot_episode_mean``: a mean under episode resamples from per-episode sums (the prediction metrics).
* ``boot_r2``: a coefficient of determination under those resamples, all at once
  as matrix products.
* ``seed_draws`` and ``two_level``: the two-level bootstrap of a run with several training seeds (seeds, then
  episodes within a seed), from each seed's own episode resamples.
* ``mcnemar``: the exact McNemar test of two success indicators on the same episodes.
* ``family_variance``: the between-family variance of success rates with the binomial noise taken out, for
  many outcome vectors at once; ``family_effect_test`` and ``boat_dispersion_test``: permutation tests of a
  family effect (families permuted within task) and of one boat's family variance above another's (boat labels
  permuted within each (task, family) cell).
* ``Est`` and ``Boot``: a number with its 95 % interval, and a statistic with its bootstrap replicates, on which
  differences, ``least``, ``most`` and ``gain_pct`` act replicate by replicate.
"""

from __future__ import annotations

from dataclasses import dataclass
from math import comb

import numpy as np

from flowmo.seeding import rng_for

#: float32's unit roundoff, 2^-24: the scale of the suite's float32 agreement rule (PROTOCOL 20) and of the
#: benchmarks' agreement counts.
UNIT_ROUNDOFF_32 = 2.0 ** -24

Z95 = 1.959963984540054


def wilson(successes, n, z: float = Z95):
    """The Wilson score interval (lo, hi) of a rate ``successes / n``, as fractions (arrays broadcast)."""
    k, n = np.asarray(successes, dtype=np.float64), np.asarray(n, dtype=np.float64)
    p = np.divide(k, n, out=np.zeros_like(k), where=n > 0)
    denom = 1 + z * z / n
    centre = (p + z * z / (2 * n)) / denom
    half = z * np.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / denom
    return centre - half, centre + half


def episode_resamples(episodes, n_boot: int, seed: int, name) -> tuple[np.ndarray, np.ndarray]:
    """(draws, inv): ``n_boot`` resamples of the distinct episodes of ``episodes`` (N,) labels, as (n_boot, E)
    draw counts, and each item's episode index (N,). Seeded by ``name`` (a str or a tuple of identity parts)
    under the master ``seed``."""
    uniq, inv = np.unique(np.asarray(episodes), return_inverse=True)
    rng = rng_for(seed, "bootstrap", *((name,) if isinstance(name, str) else name))
    draws = rng.multinomial(len(uniq), np.full(len(uniq), 1.0 / len(uniq)), size=int(n_boot)).astype(np.float64)
    return draws, inv


def episode_draws(episodes, n_boot: int, seed: int, name) -> np.ndarray:
    """(n_boot, N) weights of N items under ``episode_resamples``: an item counts as often as its episode was
    drawn."""
    draws, inv = episode_resamples(episodes, n_boot, seed, name)
    return draws[:, inv]


def boot_episode_mean(values: np.ndarray, draws: np.ndarray, inv: np.ndarray) -> np.ndarray:
    """The mean of ``values`` (N,) or (N, K) under each of ``episode_resamples``' resamples, from per-episode
    sums: (B,) or (B, K), without an (n_boot, N) weight matrix."""
    sums = np.zeros((draws.shape[1], *np.shape(values)[1:]))
    np.add.at(sums, inv, values)
    counts = np.bincount(inv, minlength=draws.shape[1]).astype(np.float64)
    return (draws @ sums) / (draws @ counts).reshape((-1,) + (1,) * (np.ndim(values) - 1))


def stratified_draws(strata, n_boot: int, seed: int, name) -> np.ndarray:
    """(n_boot, N) weights of N items resampled with replacement within each stratum (``strata`` (N,) labels):
    every resample keeps each stratum's size (a planning cell's episodes stay that cell's count)."""
    labels, inv = np.unique(np.asarray(strata), return_inverse=True)  # sorted: the same draws in any order
    rng = rng_for(seed, "bootstrap", *((name,) if isinstance(name, str) else name))
    out = np.zeros((int(n_boot), len(inv)))
    rows = np.arange(int(n_boot))[:, None]
    for s in range(len(labels)):
        idx = np.flatnonzero(inv == s)
        picks = idx[rng.integers(0, len(idx), size=(int(n_boot), len(idx)))]
        np.add.at(out, (np.broadcast_to(rows, picks.shape), picks), 1.0)
    return out


def seed_draws(n_seeds: int, n_boot: int, seed: int, name) -> np.ndarray:
    """(n_boot, S) draw counts of the S training seeds, with replacement: the outer level of ``two_level``.
    One matrix serves every statistic of a run, so the seed level is paired too."""
    rng = rng_for(seed, "bootstrap", "seeds", *((name,) if isinstance(name, str) else name))
    return rng.multinomial(int(n_seeds), np.full(int(n_seeds), 1.0 / int(n_seeds)), size=int(n_boot)).astype(
        np.float64)


def two_level(points, boots, counts: np.ndarray | None) -> tuple[float, np.ndarray]:
    """(point, replicates) of a statistic over S training seeds: its mean over the seeds, and under each
    two-level resample the mean over the drawn seeds (``counts`` (B, S): ``seed_draws``) of each drawn seed's
    replicate under its own episode resample (``boots``: S arrays (B,), each seed's bootstrap over episodes,
    drawn independently of the other seeds'). A seed drawn twice in one resample counts its one episode
    resample twice: the outer level resamples seeds, the inner one episodes within a seed. With one seed
    (``counts`` None) it is that seed's own point and replicates, unchanged: a one-seed run's intervals are
    the episode bootstrap's."""
    if counts is None or len(points) == 1:
        if len(points) != 1:
            raise ValueError(f"{len(points)} seeds' statistics need the seed draws")
        return float(points[0]), np.asarray(boots[0], dtype=np.float64)
    b = np.stack([np.asarray(x, dtype=np.float64) for x in boots], axis=1)  # (B, S)
    if b.shape != counts.shape:
        raise ValueError(f"replicates of shape {b.shape} do not match the seed draws' {counts.shape}")
    with np.errstate(invalid="ignore"):
        # a replicate that is NaN in a seed the resample did not draw does not make the resample NaN
        combined = np.where(counts > 0, b, 0.0) * counts
    return float(np.mean(points)), combined.sum(axis=1) / counts.sum(axis=1)


def percentile_interval(boot: np.ndarray, level: float = 0.95):
    """(lo, hi): the percentile interval of bootstrap replicates along axis 0."""
    tail = 100 * (1 - level) / 2
    lo, hi = np.percentile(boot, [tail, 100 - tail], axis=0)
    return lo, hi


def r2(y: np.ndarray, y_hat: np.ndarray) -> float:
    """R^2 averaged uniformly over the columns of ``y`` (N, K): scikit-learn's ``uniform_average``."""
    ss_res = ((y - y_hat) ** 2).sum(axis=0)
    ss_tot = ((y - y.mean(axis=0)) ** 2).sum(axis=0)
    return float(np.mean(1 - ss_res / ss_tot))


def boot_r2(y: np.ndarray, y_hat: np.ndarray, weights: np.ndarray) -> np.ndarray:
    """``r2`` of fixed predictions under each resample's ``weights`` (B, N): (B,)."""
    w = weights.sum(axis=1, keepdims=True)
    ss_res = weights @ (y - y_hat) ** 2
    ss_tot = weights @ (y * y) - (weights @ y) ** 2 / w
    # a column constant in a resample (an indicator target whose class the resample did not draw) has no R^2
    # there: the resample's R^2 is the mean over its other columns, and NaN where it has none
    constant = ss_tot <= 1e-12 * np.maximum(1.0, (weights @ (y * y)))
    r2 = np.where(constant, 0.0, 1 - ss_res / np.where(constant, 1.0, ss_tot))
    valid = (~constant).sum(axis=1)
    return np.where(valid > 0, r2.sum(axis=1) / np.maximum(valid, 1), np.nan)


def mcnemar(a, b) -> dict:
    """The exact (binomial) McNemar test of success indicators ``a`` and ``b`` on the same episodes.

    Returns the discordant counts (``a_only``: a succeeded and b failed; ``b_only``) and the two-sided p value
    of "a and b succeed equally often".
    """
    a, b = np.asarray(a, dtype=bool), np.asarray(b, dtype=bool)
    if a.shape != b.shape:
        raise ValueError(f"McNemar's test needs paired indicators, got shapes {a.shape} and {b.shape}")
    n10, n01 = int((a & ~b).sum()), int((~a & b).sum())
    n = n10 + n01
    if n == 0:
        return {"a_only": 0, "b_only": 0, "p": 1.0}
    tail = sum(comb(n, k) for k in range(min(n10, n01) + 1)) / 2 ** n
    return {"a_only": n10, "b_only": n01, "p": min(1.0, 2 * tail)}


def _one_hot(labels) -> tuple[np.ndarray, np.ndarray]:
    """(levels, (N, L) indicator matrix) of ``labels`` (N,), levels sorted."""
    levels, inv = np.unique(np.asarray(labels), return_inverse=True)
    return levels, (inv[:, None] == np.arange(len(levels))[None, :]).astype(np.float64)


def family_variance(success: np.ndarray, family, cell, weights=None) -> np.ndarray:
    """The variance across flow families of the true success rates, estimated without the binomial noise.

    ``success`` (..., N) 0/1 outcomes of N episodes (any leading axes: permutations, resamples); ``family``
    (N,) their flow families and ``cell`` (N,) their (task, family) cells, nested in the families. With p_f
    family f's observed rate, the sample variance of the p_f over the F families (ddof 1) has expectation
    var(true rates) + mean_f Var(p_f). Var(p_f) = sum over f's cells c of n_c p_c (1 - p_c) / n_f^2, whose
    unbiased estimate takes n_c / (n_c - 1) p_c (1 - p_c) per cell (cells of one episode: the family's episodes
    taken as one binomial). So the estimate is unbiased: about 0 for a boat whose failures do not depend on the
    family, whatever its mean success (a 100 % boat gives exactly 0), unlike a max - min range, which binomial
    noise alone inflates for a mid-range boat. Fractions squared; may be negative. ``weights`` (..., N): each
    episode's count in a bootstrap resample (``stratified_draws``, by cell)."""
    s = np.asarray(success, dtype=np.float64)
    w = np.ones(s.shape[-1]) if weights is None else np.asarray(weights, dtype=np.float64)
    _, fam = _one_hot(family)
    _, cel = _one_hot(cell)
    if np.any((cel.T @ fam > 0).sum(axis=1) != 1):
        raise ValueError("every (task, family) cell must lie in one family")
    n_f, n_c = w @ fam, w @ cel
    p_f = ((w * s) @ fam) / n_f
    if np.min(n_c) >= 2:
        p_c = ((w * s) @ cel) / n_c
        per_cell = n_c * n_c / (n_c - 1) * p_c * (1 - p_c)  # n_c x the unbiased p_c (1 - p_c)
        noise = (per_cell @ ((cel.T @ fam) > 0).astype(np.float64)) / n_f ** 2
    else:
        noise = p_f * (1 - p_f) / np.maximum(n_f - 1, 1)
    return p_f.var(axis=-1, ddof=1) - noise.mean(axis=-1)


def _shuffle_within(groups, n_perm: int, rng) -> np.ndarray:
    """(n_perm, N) index arrays, each a permutation of the N items that keeps every item in its group."""
    groups = np.asarray(groups)
    out = np.tile(np.arange(len(groups)), (int(n_perm), 1))
    for g in np.unique(groups):
        idx = np.flatnonzero(groups == g)
        keys = rng.random((int(n_perm), len(idx)))
        out[:, idx] = idx[np.argsort(keys, axis=1)]
    return out


def _p_values(observed: float, null: np.ndarray) -> tuple[float, float]:
    """One-sided permutation p values (greater, less), counting the observed arrangement among the null's."""
    n = len(null)
    return (1 + int((null >= observed - 1e-12).sum())) / (n + 1), (1 + int((null <= observed + 1e-12).sum())) / (n + 1)


def family_effect_test(success, family, task, n_perm: int, rng) -> dict:
    """Does success depend on the flow family? The observed rates' variance across families against its
    distribution with the families permuted within each task (the null: given the task, the family does not
    matter; exact for any success rate and any episode count). Returns the statistic (the family rates' sample
    variance, fractions squared) and the one-sided p value of "more variance than chance"."""
    s = np.asarray(success, dtype=np.float64)
    _, fam = _one_hot(family)
    stat = lambda x: ((x @ fam) / fam.sum(axis=0)).var(axis=-1, ddof=1)
    null = stat(s[_shuffle_within(task, n_perm, rng)])
    return {"variance": float(stat(s)), "p": _p_values(float(stat(s)), null)[0]}


def boat_dispersion_test(a, b, family, cell, n_perm: int, rng) -> dict:
    """Is boat ``a``'s between-family variance of success (``family_variance``) above boat ``b``'s? ``a`` and
    ``b`` (N,) outcomes on the same grid (``family``, ``cell`` per episode). The null distribution of the
    difference comes from the data: the two boats' outcomes of each cell pooled and dealt out again at random
    (boat labels permuted within each (task, family) cell). Returns the difference and each boat's variance
    (fractions squared) and the one-sided p values ``p_greater`` (a above b) and ``p_less``."""
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.shape != b.shape:
        raise ValueError(f"the two boats need outcomes on the same grid, got shapes {a.shape} and {b.shape}")
    family, cell = np.asarray(family), np.asarray(cell)
    va, vb = float(family_variance(a, family, cell)), float(family_variance(b, family, cell))
    both = np.concatenate([a, b])
    perm = _shuffle_within(np.concatenate([cell, cell]), n_perm, rng)
    dealt = both[perm]
    n = len(a)
    null = family_variance(dealt[:, :n], family, cell) - family_variance(dealt[:, n:], family, cell)
    greater, less = _p_values(va - vb, null)
    return {"difference": va - vb, "a": va, "b": vb, "p_greater": greater, "p_less": less}


# ---- a statistic with its interval -------------------------------------------------------------------------

#: The level of every interval.
LEVEL = 0.95


@dataclass(frozen=True)
class Est:
    """A number and its 95 % interval."""

    value: float
    lo: float
    hi: float

    def text(self, fmt="{:.3f}") -> str:
        if not np.isfinite(self.value):
            return "n/a"
        if self.lo == self.hi == self.value:
            return fmt.format(self.value)
        return f"{fmt.format(self.value)} [{fmt.format(self.lo)}, {fmt.format(self.hi)}]"


class Boot:
    """A statistic's point value and its bootstrap replicates; differences and minima act on both."""

    def __init__(self, point, boot):
        self.point, self.boot = float(point), np.asarray(boot, dtype=np.float64)

    def __sub__(self, other: Boot) -> Boot:
        return Boot(self.point - other.point, self.boot - other.boot)

    def est(self) -> Est:
        ok = self.boot[np.isfinite(self.boot)]
        lo, hi = percentile_interval(ok, LEVEL) if ok.size else (np.nan, np.nan)
        return Est(self.point, float(lo), float(hi))


def least(*stats: Boot) -> Boot:
    """The smallest of several statistics, replicate by replicate."""
    return Boot(min(s.point for s in stats), np.min([s.boot for s in stats], axis=0))


def most(*stats: Boot) -> Boot:
    """The largest of several statistics, replicate by replicate."""
    return Boot(max(s.point for s in stats), np.max([s.boot for s in stats], axis=0))


def gain_pct(mine: Boot, closest: Boot) -> Boot:
    """Percent by which ``mine`` is below ``closest``."""
    return Boot(100 * (1 - mine.point / closest.point), 100 * (1 - mine.boot / closest.boot))
