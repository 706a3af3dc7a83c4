"""The four planning tasks and a vectorized tracker of task progress.

* ``reach``: drive to one goal 3-5 m from the start.
* ``station_keeping``: reach a station 1-2 m from the start and *hold* it:
  stay within the goal radius for ``HOLD_STEPS`` consecutive steps.
* ``square``: the four corners of a square (side 2.5-3.5 m, random
  orientation) in order, starting next to the last corner, so the boat goes
  once around and the terminal goal closes the square.
* ``zigzag``: five waypoints alternating 1 m to either side of a line, 1.6 m
  apart along it.

The active goal advances when the boat comes within ``GOAL_RADIUS`` (0.65 m,
the paper's success radius) of it; an episode succeeds when it reaches the
terminal goal (station keeping: holds it) before the task's step limit.
Every draw comes from the generator passed in, so a cell's episodes are the
same for every method.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flowmo.names import TASKS

GOAL_RADIUS = 0.65
HOLD_STEPS = 30
STEP_LIMITS = {"reach": 300, "station_keeping": 300, "square": 600, "zigzag": 600}
MAX_GOALS = 5
INSIDE = (1.0, 9.0)  # every goal lies in this square


@dataclass(frozen=True)
class TaskInstance:
    task: str
    start: np.ndarray  # (3,) x, y, psi
    goals: np.ndarray  # (G, 2) in visiting order; the last is the terminal goal

    @property
    def step_limit(self) -> int:
        return STEP_LIMITS[self.task]


def _unit(a):
    return np.array([np.cos(a), np.sin(a)])


def sample_task(task: str, rng: np.random.Generator) -> TaskInstance:
    """Draw one instance of ``task``: start pose and goals."""
    if task not in TASKS:
        raise ValueError(f"unknown task {task!r}; expected one of {TASKS}")
    heading = rng.uniform(-np.pi, np.pi)
    if task in ("reach", "station_keeping"):
        lo, hi = (3.0, 5.0) if task == "reach" else (1.0, 2.0)
        start = rng.uniform(2.0, 8.0, 2)
        cand = start + rng.uniform(lo, hi, (64, 1)) * np.stack([np.cos(a := rng.uniform(0, 2 * np.pi, 64)),
                                                               np.sin(a)], -1)
        ok = np.flatnonzero(np.all((cand >= INSIDE[0] + 0.5) & (cand <= INSIDE[1] - 0.5), axis=1))
        goal = cand[ok[0]] if ok.size else np.full(2, 5.0)
        return TaskInstance(task, np.array([*start, heading]), goal[None])
    rot = rng.uniform(0, 2 * np.pi)
    e, n = _unit(rot), _unit(rot + np.pi / 2)
    if task == "square":
        side = rng.uniform(2.5, 3.5)
        centre = rng.uniform(4.0, 6.0, 2)
        corners = np.array([centre + 0.5 * side * (sx * e + sy * n) for sx, sy in ((1, 1), (-1, 1), (-1, -1), (1, -1))])
        start = corners[-1] + 0.5 * (rng.uniform(-1, 1, 2))
        return TaskInstance(task, np.array([*start, heading]), corners)
    centre = rng.uniform(4.5, 5.5, 2)
    k = np.arange(5)
    goals = centre + (k[:, None] - 2) * 1.6 * e + np.where(k % 2 == 0, 1.0, -1.0)[:, None] * n
    start = centre - 4.2 * e
    return TaskInstance(task, np.array([*start, heading]), np.clip(goals, *INSIDE))


class Tracker:
    """Progress of n episodes through their goals: active goal, hold counters, success, steps."""

    def __init__(self, instances: list[TaskInstance]):
        n = len(instances)
        self.n = n
        self.goals = np.zeros((n, MAX_GOALS, 2))
        self.n_goals = np.array([len(t.goals) for t in instances])
        for i, t in enumerate(instances):  # ragged goal lists, once per episode
            self.goals[i, : len(t.goals)] = t.goals
            self.goals[i, len(t.goals):] = t.goals[-1]
        self.starts = np.stack([t.start[:2] for t in instances])
        self.station = np.array([t.task == "station_keeping" for t in instances])
        self.limit = np.array([t.step_limit for t in instances])
        self.idx = np.zeros(n, dtype=np.int64)
        self.hold = np.zeros(n, dtype=np.int64)
        self.success = np.zeros(n, dtype=bool)
        self.steps = np.zeros(n, dtype=np.int64)
        self.rows = np.arange(n)

    @property
    def done(self) -> np.ndarray:
        return self.success | (self.steps >= self.limit)

    def goal(self) -> np.ndarray:
        """Active goal (n, 2)."""
        return self.goals[self.rows, self.idx]

    def segment_start(self) -> np.ndarray:
        """Start of the active route segment (n, 2): the previous goal, or the start position."""
        prev = self.goals[self.rows, np.maximum(self.idx - 1, 0)]
        return np.where((self.idx == 0)[:, None], self.starts, prev)

    def terminal(self) -> np.ndarray:
        return self.goals[self.rows, self.n_goals - 1]

    def terminal_distance(self, xy: np.ndarray) -> np.ndarray:
        return np.linalg.norm(xy - self.terminal(), axis=1)

    def update(self, xy: np.ndarray) -> None:
        """Account one executed step of the episodes not yet done, ending at positions ``xy`` (n, 2)."""
        live = ~self.done
        self.steps += live
        reached = (np.linalg.norm(xy - self.goal(), axis=1) < GOAL_RADIUS) & live
        last = self.idx == self.n_goals - 1
        self.hold = np.where(reached & last, self.hold + 1, 0)
        self.success |= last & reached & (~self.station | (self.hold >= HOLD_STEPS))
        self.idx = np.where(reached & ~last, self.idx + 1, self.idx)
