"""Run LOS controllers on the true simulator, a batch of episodes at once, and record each episode.

Record per episode: success, final distance to the terminal goal, energy
sum_t ||a_t||^2 over the executed steps, steps (to success or the step
limit), and the trajectory (poses, actions) for the figures.  An episode
stops at success; the batch stops when every episode has stopped.
"""

from __future__ import annotations

import numpy as np

from flowmo.plan.los import LOSController
from flowmo.plan.tasks import TaskInstance, Tracker
from flowmo.sim import STATE_DIM, WORKSPACE, Dynamics


def run_los(method: str, boats, params: np.ndarray, flows, instances: list[TaskInstance], dt: float,
            substeps: int) -> dict:
    """Episodes of one LOS method; every argument lists one entry per episode."""
    n = len(instances)
    dyn = Dynamics(list(boats), params, flows, dt, substeps)
    tracker = Tracker(instances)
    ctrl = LOSController(method, boats, dt)
    state = np.zeros((n, STATE_DIM))
    state[:, :3] = np.stack([t.start for t in instances])
    T = int(tracker.limit.max())
    poses = np.full((n, T + 1, 3), np.nan)
    actions = np.zeros((n, T, 3))
    poses[:, 0] = state[:, :3]
    energy = np.zeros(n)
    for t in range(T):
        live = ~tracker.done
        if not live.any():
            break
        flow = dyn.flow.velocity(state[dyn.order, :2])[dyn.inverse] if method == "oracle_los" else None
        a = ctrl.act(state[:, :3], tracker.segment_start(), tracker.goal(), flow)
        a = np.where(live[:, None], a, 0.0)
        state = np.where(live[:, None], dyn.step(state, a), state)
        energy += (a * a).sum(axis=1)
        actions[:, t] = a
        poses[live, t + 1] = state[live, :3]
        tracker.update(state[:, :2])
    return {
        "success": tracker.success.copy(),
        "final_distance": tracker.terminal_distance(state[:, :2]),
        "energy": energy,
        "steps": tracker.steps.copy(),
        "poses": poses,
        "actions": actions,
    }


class OraclePredictor:
    """The true simulator as the planner's model: a privileged oracle, for tests of planner and cost only."""

    def __init__(self, boats, params, flows, dt, substeps, candidates):
        self.n_cand = candidates
        rep = lambda xs: [x for x in xs for _ in range(candidates)]
        self.dyn = Dynamics(rep(list(boats)), np.repeat(params, candidates, axis=0), rep(list(flows)), dt, substeps)
        self.state = None

    def observe(self, state, action=None):
        self.state = state

    def __call__(self, cand):
        E, N, Hp, _ = cand.shape
        s0 = np.repeat(self.state, N, axis=0)
        traj = self.dyn.rollout(s0, cand.reshape(E * N, Hp, 3))
        poses = np.stack([traj[..., 0] / WORKSPACE, traj[..., 1] / WORKSPACE, np.cos(traj[..., 2]),
                          np.sin(traj[..., 2])], axis=-1)
        return poses.reshape(E, N, Hp + 1, 4)


def run_planned(predictor, planner, boats, params, flows, instances, dt, substeps, replan_every=1) -> dict:
    """Episodes driven by the sampling planner over ``predictor``; the same record as ``run_los``."""
    n = len(instances)
    dyn = Dynamics(list(boats), params, flows, dt, substeps)
    tracker = Tracker(instances)
    state = np.zeros((n, STATE_DIM))
    state[:, :3] = np.stack([t.start for t in instances])
    T = int(tracker.limit.max())
    poses = np.full((n, T + 1, 3), np.nan)
    actions = np.zeros((n, T, 3))
    poses[:, 0] = state[:, :3]
    energy = np.zeros(n)
    plan = None
    predictor.observe(state)
    for t in range(T):
        live = ~tracker.done
        if not live.any():
            break
        k = t % replan_every
        if k == 0:
            if plan is not None:
                planner.shift(replan_every)
            plan = planner.plan(predictor, tracker.goals, tracker.idx, tracker.n_goals)
        a = np.where(live[:, None], plan[:, k], 0.0)
        state = np.where(live[:, None], dyn.step(state, a), state)
        predictor.observe(state, a)
        energy += (a * a).sum(axis=1)
        actions[:, t] = a
        poses[live, t + 1] = state[live, :3]
        tracker.update(state[:, :2])
    return {
        "success": tracker.success.copy(),
        "final_distance": tracker.terminal_distance(state[:, :2]),
        "energy": energy,
        "steps": tracker.steps.copy(),
        "poses": poses,
        "actions": actions,
    }
