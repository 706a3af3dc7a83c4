"""The shared sampling planner: cross-entropy method over action sequences, with a route-aware cost.

One planner serves every world model: it only needs a ``predict`` function
that maps candidate action sequences (E, N, Hp, 3) of E episodes to
predicted normalized poses (E, N, Hp + 1, 4) (h = 0 is the current pose).
Per decision: ``iterations`` rounds of ``candidates`` Gaussian samples
around the current mean (clipped to [-1, 1]; the twin's third command held
at 0; the mean itself is always one of the candidates), refitting mean and
standard deviation to the ``elites`` lowest-cost sequences.  The next
decision warm-starts from the mean shifted by the executed steps.

Sampling as in iCEM (Pinneri et al. 2020), for every learned method alike:
the noise along the horizon is coloured, with power spectrum 1/f^beta
(``noise_beta``; 0 is the white noise of plain CEM), so a sequence holds a
command long enough to turn and thrust, where white noise averaged over a
few elites cancels to near-zero commands; and the ``carry_elites`` best
sequences of a round are candidates of the next, so a round never loses
its best.  paper/PROTOCOL.md, section 16, has the measurements.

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
from flowmo.sim.noise import coloured_noise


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
    noise_beta: float = 0.0
    carry_elites: int = 0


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
    """Cross-entropy planning for E episodes at once (numpy, seeded by the caller's generators).

    ``rng`` is one generator for all E episodes, or a list of (generator, count) blocks of consecutive
    episodes (counts summing to E): several cells planned together in lock-step, each block drawing its
    noise from its own cell's generator exactly as that cell planned alone would, so grouping changes no
    draw.
    """

    def __init__(self, settings: PlannerSettings, twin: np.ndarray, rng):
        self.s = settings
        self.twin = np.asarray(twin, dtype=bool)
        E, Hp = len(self.twin), settings.horizon
        self.blocks = list(rng) if isinstance(rng, (list, tuple)) else [(rng, E)]
        if sum(int(c) for _, c in self.blocks) != E:
            raise ValueError(f"the planner's generator blocks cover {sum(int(c) for _, c in self.blocks)} "
                             f"episodes, not its {E}")
        self.mean = np.zeros((E, Hp, 3))

    def _noise(self, shape: tuple) -> np.ndarray:
        """Sampling noise (E, ...) of ``shape``: each block's rows from that block's generator."""
        return np.concatenate([coloured_noise(r, (int(c), *shape[1:]), self.s.noise_beta)
                               for r, c in self.blocks])

    def plan(self, predict, goals, idx, n_goals, live=None) -> np.ndarray:
        """The planned action sequences' means (E, Hp, 3) after refinement; ``predict`` as in the module doc.

        ``live`` (E,) bool, if given, plans only those episodes (``predict(cand, rows)`` is then asked for
        their rows alone); the others keep their means. Every episode's noise is still drawn, so which
        episodes are live changes no live episode's draws.
        """
        s = self.s
        E, Hp = self.mean.shape[:2]
        rows = None if live is None or np.all(live) else np.flatnonzero(live)
        sel = slice(None) if rows is None else rows
        mean, twin = self.mean[sel], self.twin[sel]
        goals, idx, n_goals = goals[sel], idx[sel], n_goals[sel]
        std = np.full(mean.shape, s.init_std)
        carried = None
        for _ in range(s.iterations):
            noise = self._noise((E, s.candidates, Hp, 3))[sel]
            cand = np.clip(mean[:, None] + std[:, None] * noise, -1.0, 1.0)
            cand[:, 0] = mean  # keep the incumbent
            if carried is not None:  # and the previous round's best
                cand[:, 1:1 + carried.shape[1]] = carried
            cand[twin, :, :, 2] = 0.0
            poses = predict(cand) if rows is None else predict(cand, rows)
            pos = poses[:, :, 1:, :2] * WORKSPACE
            cost = route_cost(pos, goals, idx, n_goals)
            cost += s.effort_weight * (cand ** 2).sum(axis=(2, 3))
            elite = np.argsort(cost, axis=1, kind="stable")[:, : s.elites]
            best = np.take_along_axis(cand, elite[:, :, None, None], axis=1)
            carried = best[:, : s.carry_elites] if s.carry_elites else None
            mean = best.mean(axis=1)
            std = np.maximum(best.std(axis=1), s.min_std)
        if rows is None:
            self.mean = mean
        else:
            self.mean = self.mean.copy()
            self.mean[rows] = mean
        return self.mean

    def shift(self, steps: int) -> None:
        """Warm start: drop the executed steps, repeat the last planned action."""
        if steps > 0:
            self.mean = np.concatenate([self.mean[:, steps:], np.repeat(self.mean[:, -1:], steps, axis=1)], axis=1)
