"""The shared sampling planner: cross-entropy method over action sequences, with a route-aware cost.

One planner serves every world model: it only needs a ``predict`` function
that maps candidate action sequences (E, N, Hp, 3) of E episodes to
predicted normalized poses (E, N, Hp + 1, 4) (h = 0 is the current pose).
Per decision: ``iterations`` rounds of ``candidates`` Gaussian samples
around the current mean (clipped to [-1, 1]; the twin's third command held
at 0; the mean itself is always one of the candidates), refitting mean and
standard deviation to the ``elites`` lowest-cost sequences.  The next
decision warm-starts from the mean shifted by the executed steps.

Route-aware cost of a predicted trajectory (positions in metres), summed
over the predicted steps: the distance still to go along the route, i.e.
the distance to the candidate's active goal plus the route length from that
goal to the terminal one, where a predicted arrival within the goal radius
advances that candidate's goal (so progress along the route lowers the cost
and passing a waypoint is never penalized); plus ``effort_weight`` times
sum ||a||^2.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flowmo.plan.tasks import GOAL_RADIUS
from flowmo.sim import WORKSPACE


@dataclass(frozen=True)
class PlannerSettings:
    """The planner's budget and sampling (``plan.planner`` in the config, where their values live)."""

    candidates: int
    horizon: int
    iterations: int
    elites: int
    init_std: float
    min_std: float
    effort_weight: float


def route_cost(pos: np.ndarray, goals: np.ndarray, idx: np.ndarray, n_goals: np.ndarray) -> np.ndarray:
    """Cost (E, N) of predicted positions pos (E, N, Hp, 2) [m]: the distance still to go along the route.

    At every predicted step: the distance to the candidate's active goal plus the route length from that
    goal to the terminal one, so arriving at a waypoint (which advances the goal) never raises the cost.
    ``goals`` (E, G, 2) padded with the terminal goal, ``idx`` (E,) the active goal, ``n_goals`` (E,).
    """
    E, N, Hp, _ = pos.shape
    legs = np.linalg.norm(np.diff(goals, axis=1), axis=-1)  # (E, G-1); zero past the terminal goal
    tail = np.concatenate([np.cumsum(legs[:, ::-1], axis=1)[:, ::-1], np.zeros((E, 1))], axis=1)  # (E, G)
    k = np.broadcast_to(idx[:, None], (E, N)).copy()
    cost = np.zeros((E, N))
    rows = np.arange(E)[:, None]
    last = (n_goals - 1)[:, None]
    for h in range(Hp):  # the horizon is short; everything inside is vectorized over episodes and candidates
        d = np.linalg.norm(pos[:, :, h] - goals[rows, k], axis=-1)
        cost += d + tail[rows, k]
        k = np.where((d < GOAL_RADIUS) & (k < last), k + 1, k)
    return cost


class CEMPlanner:
    """Cross-entropy planning for E episodes at once (numpy, seeded by the caller's generator)."""

    def __init__(self, settings: PlannerSettings, twin: np.ndarray, rng: np.random.Generator):
        self.s = settings
        self.twin = np.asarray(twin, dtype=bool)
        self.rng = rng
        E, Hp = len(self.twin), settings.horizon
        self.mean = np.zeros((E, Hp, 3))

    def plan(self, predict, goals, idx, n_goals) -> np.ndarray:
        """The planned action sequences' means (E, Hp, 3) after refinement; ``predict`` as in the module doc."""
        s = self.s
        E, Hp = self.mean.shape[:2]
        std = np.full((E, Hp, 3), s.init_std)
        mean = self.mean
        for _ in range(s.iterations):
            noise = self.rng.standard_normal((E, s.candidates, Hp, 3))
            cand = np.clip(mean[:, None] + std[:, None] * noise, -1.0, 1.0)
            cand[:, 0] = mean  # keep the incumbent
            cand[self.twin, :, :, 2] = 0.0
            poses = predict(cand)
            pos = poses[:, :, 1:, :2] * WORKSPACE
            cost = route_cost(pos, goals, idx, n_goals)
            cost += s.effort_weight * (cand ** 2).sum(axis=(2, 3))
            elite = np.argsort(cost, axis=1, kind="stable")[:, : s.elites]
            best = np.take_along_axis(cand, elite[:, :, None, None], axis=1)
            mean = best.mean(axis=1)
            std = np.maximum(best.std(axis=1), s.min_std)
        self.mean = mean
        return mean

    def shift(self, steps: int) -> None:
        """Warm start: drop the executed steps, repeat the last planned action."""
        if steps > 0:
            self.mean = np.concatenate([self.mean[:, steps:], np.repeat(self.mean[:, -1:], steps, axis=1)], axis=1)
