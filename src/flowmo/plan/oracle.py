"""The true simulator as the planner's model: a privileged diagnostic, not one of the paper's methods.

It gives the planner perfect predictions, so its success at a budget is the best any world model could reach
with the shared planner at that budget (the planner's ceiling). The grid runs it as its diagnostic method
``ceiling`` (``flowmo.plan.cell``), on the same paired episodes as every method; the tests use it to check the
planner and its cost.
"""

from __future__ import annotations

import numpy as np

from flowmo.plan.planner import CEMPlanner
from flowmo.plan.runner import run_planned
from flowmo.sim import Dynamics, pose_targets


class OraclePredictor:
    """Predicts candidates' poses by simulating them from the episodes' true states, flows and parameters."""

    def __init__(self, boats, params, flows, dt, substeps, candidates):
        rep = lambda xs: [x for x in xs for _ in range(candidates)]
        self.dyn = Dynamics(rep(list(boats)), np.repeat(params, candidates, axis=0), rep(list(flows)), dt, substeps)
        self.state = None

    def observe(self, state, action=None):
        self.state = state

    def __call__(self, cand):
        E, N, Hp, _ = cand.shape
        traj = self.dyn.rollout(np.repeat(self.state, N, axis=0), cand.reshape(E * N, Hp, 3))
        return pose_targets(traj).reshape(E, N, Hp + 1, 4)


def run_oracle_planned(boat: str, instances, params, flows, settings, replan_every: int, rng, dt, substeps) -> dict:
    """The shared planner over the true simulator for a batch of ``boat``'s episodes (its ceiling)."""
    n = len(instances)
    predictor = OraclePredictor([boat] * n, params, flows, dt, substeps, settings.candidates)
    planner = CEMPlanner(settings, np.full(n, boat == "twin"), rng)
    return run_planned(predictor, planner, [boat] * n, params, flows, instances, dt, substeps, replan_every)
