"""Run episodes on the true simulator, a batch at once, under a LOS controller or the sampling planner.

Record per episode: success, final distance to the terminal goal, energy
sum_t ||a_t||^2 over the executed steps, steps (to success or the step
limit), and the trajectory (poses, actions) for the figures.  An episode
stops at success; the batch stops when every episode has stopped.
"""

from __future__ import annotations

import numpy as np

from flowmo.plan.los import LOSController, LOSSettings
from flowmo.plan.tasks import TaskInstance, Tracker
from flowmo.sim import STATE_DIM, Dynamics


def run_episodes(policy, boats, params: np.ndarray, flows, instances: list[TaskInstance], dt: float,
                 substeps: int, observe=None) -> dict:
    """The closed loop shared by every method.

    ``policy(t, state, tracker, dyn)`` returns (n, 3) commands for the (n, 9) true states; ``observe(state,
    action)``, if given, is told every new state and the action that led to it (the initial state with
    ``action=None``).  Every argument lists one entry per episode.
    """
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
    if observe is not None:
        observe(state, None)
    for t in range(T):
        live = ~tracker.done
        if not live.any():
            break
        a = np.where(live[:, None], policy(t, state, tracker, dyn), 0.0)
        state = np.where(live[:, None], dyn.step(state, a), state)
        if observe is not None:
            observe(state, a)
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


def run_los(method: str, boats, params: np.ndarray, flows, instances: list[TaskInstance], dt: float,
            substeps: int, settings: LOSSettings) -> dict:
    """Episodes of one LOS method under the controllers' ``settings`` (``plan.los``)."""
    ctrl = LOSController(method, boats, dt, settings)

    def policy(t, state, tracker, dyn):
        flow = dyn.flow.velocity(state[dyn.order, :2])[dyn.inverse] if method == "oracle_los" else None
        return ctrl.act(state[:, :3], tracker.segment_start(), tracker.goal(), flow)

    return run_episodes(policy, boats, params, flows, instances, dt, substeps)


def run_planned(predictor, planner, boats, params, flows, instances, dt, substeps, replan_every=1,
                live_only=False, on_plan=None) -> dict:
    """Episodes driven by the sampling planner over ``predictor`` (replanning every ``replan_every`` steps).

    ``live_only``: each decision plans only the episodes still running (the predictor takes ``rows``); an
    episode's own draws and plans are the same either way, up to the float order of the batched products.
    ``on_plan(t, state, tracker, mean)``, if given, is told every decision's plan (the ladder's measurements).
    """
    plan = {}

    def policy(t, state, tracker, dyn):
        k = t % replan_every
        if k == 0:
            if "mean" in plan:
                planner.shift(replan_every)
            live = ~tracker.done if live_only else None
            plan["mean"] = planner.plan(predictor, tracker.goals, tracker.idx, tracker.n_goals, live)
            if on_plan is not None:
                on_plan(t, state, tracker, plan["mean"])
        return plan["mean"][:, k]

    return run_episodes(policy, boats, params, flows, instances, dt, substeps, observe=predictor.observe)
