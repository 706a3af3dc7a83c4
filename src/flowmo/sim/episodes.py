"""Episodes and the five trajectory-generation modes (paper: "Training and Evaluation").

Each episode draws, from its own generator ``rng_for(seed, "episode", split,
index)`` and in this order: morphology, flow family, mode, physical
parameters, flow instance, initial state, then the mode's inputs.  So an
episode is the same whatever batch it is simulated in, and the train and test
splits share no episode, flow instance or parameter draw.

Modes (``MODES``):

* ``random_action``: piecewise-constant commands, uniform in [-1, 1], each held
  until a change that happens with probability ``1/hold`` per step (hold
  uniform in ``data.random_action.hold``, [4, 20] steps, per episode); or,
  with ``data.random_action.spectrum: coloured``, blocks of ``block`` steps,
  each a mean uniform in [-1, 1] plus coloured noise (power spectrum
  1/f^beta along the block) of standard deviation ``spread``, clipped: at
  the default's block 45, spread 0.6 and beta 2, commands drawn as the
  planner samples its candidates.
* ``push_and_coast``: alternating pushes (8-30 steps of one random command,
  mostly forward) and coasts (15-60 steps of zero command): momentum and drift.
* ``passive_drift``: zero command throughout; the boat keeps its initial
  momentum and is carried by the flow.
* ``goal_seeking``: a closed-loop pilot steers to a random goal, and to a new
  random goal each time it comes within ``REACH`` of the current one.
* ``waypoint_following``: the same pilot follows a route: the corners of a
  random polygon (3-6 corners) around a random centre, cycled.

The closed-loop pilot (``pilot_actions``) is a simple heading-and-speed law
with per-episode speed and gain, plus Ornstein-Uhlenbeck command noise of a
per-episode scale (``data.pilot``), so closed-loop episodes differ in style.  For the twin
boat action[2] is always 0.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flowmo.seeding import int_seed_for, rng_for
from flowmo.sim.dynamics import STATE_DIM, WORKSPACE, Dynamics
from flowmo.sim.flows import FLOW_FAMILIES, Flow, make_flow
from flowmo.sim.noise import coloured_noise
from flowmo.sim.vehicles import BOATS, MORPHOLOGIES, VehicleParams, sample_vehicle

MODES = ("random_action", "push_and_coast", "passive_drift", "goal_seeking", "waypoint_following")
CLOSED_LOOP = ("goal_seeking", "waypoint_following")
N_GOALS = 16  # goals stored per closed-loop episode (cycled)
REACH = 0.5  # pilot's goal-reached radius [m]
GOAL_MARGIN = 1.0  # goals lie in [GOAL_MARGIN, 10 - GOAL_MARGIN]^2


@dataclass(frozen=True)
class EpisodeSpec:
    """Everything that defines one episode before simulation."""

    split: str
    index: int
    seed: int  # a 63-bit seed derived from (master seed, split, index), for traceability
    boat: str
    mode: str
    params: VehicleParams
    flow: Flow
    state0: np.ndarray  # (9,)
    open_actions: np.ndarray  # (T, 3); zeros for closed-loop modes
    goals: np.ndarray  # (N_GOALS, 2); unused for open-loop modes
    pilot: np.ndarray  # (3,) cruise command, heading gain, noise scale
    noise: np.ndarray  # (T, 3) unit OU noise for the pilot


def _choice(rng, weights: dict, names):
    w = np.array([float(weights[k]) for k in names])
    return names[int(rng.choice(len(names), p=w / w.sum()))]


def _piecewise_constant(rng, T, p_change, low, high):
    """(T, 3) commands uniform in [low, high], resampled with probability p_change per step."""
    seg = np.cumsum(rng.random(T) < p_change)
    values = rng.uniform(low, high, size=(T + 1, 3))
    return values[seg]


def _coloured_commands(rng, T, block: int, spread: float, beta: float):
    """(T, 3) commands in blocks of ``block`` steps, each a mean uniform in [-1, 1] plus coloured noise
    (``flowmo.sim.noise.coloured_noise``, exponent ``beta``) of standard deviation ``spread``, clipped."""
    blocks = -(-T // block)
    mean = rng.uniform(-1.0, 1.0, (blocks, 1, 3))
    noise = coloured_noise(rng, (blocks, block, 3), beta)
    return np.clip(mean + spread * noise, -1.0, 1.0).reshape(-1, 3)[:T]


def _push_and_coast(rng, T, boat):
    lengths = np.empty(2 * (T // 25 + 2), dtype=np.int64)
    lengths[0::2] = rng.integers(8, 31, lengths.size // 2)  # pushes
    lengths[1::2] = rng.integers(15, 61, lengths.size // 2)  # coasts
    start = rng.integers(0, 2)  # begin with a push or a coast
    seg = np.searchsorted(np.cumsum(lengths[start:]), np.arange(T), side="right") + start
    if boat == "twin":
        base = rng.uniform(0.2, 0.9, lengths.size)
        diff = rng.uniform(-0.5, 0.5, lengths.size)
        cmd = np.stack([base - diff, base + diff, np.zeros_like(base)], -1)
    else:
        cmd = rng.uniform(-1.0, 1.0, (lengths.size, 3))
        cmd[:, :2] = np.abs(cmd[:, :2]) * rng.choice([-1.0, 1.0], (lengths.size, 1), p=[0.2, 0.8])
    cmd[1::2] = 0.0
    return cmd[seg]


def _route(rng):
    """Corners of a random polygon route, cycled to N_GOALS goals."""
    k = int(rng.integers(3, 7))
    c = rng.uniform(3.5, 6.5, 2)
    radius = rng.uniform(1.5, 3.5)
    ang = rng.uniform(0, 2 * np.pi) + np.sign(rng.random() - 0.5) * np.linspace(0, 2 * np.pi, k, endpoint=False)
    pts = c + radius * np.stack([np.cos(ang), np.sin(ang)], -1)
    return np.clip(pts[np.arange(N_GOALS) % k], GOAL_MARGIN, WORKSPACE - GOAL_MARGIN)


def _ou_noise(rng, T, theta):
    """Ornstein-Uhlenbeck noise (T, 3): x_t = (1 - theta) x_{t-1} + sqrt(2 theta) e_t, of stationary variance
    2 / (2 - theta) (1.08 at the default's 0.15), starting from 0."""
    from scipy.signal import lfilter  # scipy.signal takes 1 s to import; only dataset generation needs it

    return lfilter([np.sqrt(2 * theta)], [1.0, -(1.0 - theta)], rng.standard_normal((T, 3)), axis=0)


def sample_episode(seed: int, split: str, index: int, sim_cfg: dict, data_cfg: dict) -> EpisodeSpec:
    """Draw episode ``index`` of ``split`` from its own seed."""
    rng = rng_for(seed, "episode", split, int(index))
    T = int(data_cfg["steps"])
    boat = _choice(rng, data_cfg["boats"], BOATS)
    family = _choice(rng, data_cfg["flow_families"], FLOW_FAMILIES)
    mode = _choice(rng, data_cfg["modes"], MODES)
    params = sample_vehicle(boat, rng, sim_cfg["boats"])
    flow = make_flow(family, rng, sim_cfg["flows"])
    ini = data_cfg["initial"]
    state0 = np.zeros(STATE_DIM)
    state0[0:2] = rng.uniform(ini["margin"], WORKSPACE - ini["margin"], 2)
    state0[2] = rng.uniform(-np.pi, np.pi)
    state0[3] = rng.uniform(*ini["surge"])
    state0[4] = rng.uniform(*ini["sway"])
    state0[5] = rng.uniform(*ini["yaw_rate"])
    open_actions = np.zeros((T, 3))
    goals = np.zeros((N_GOALS, 2))
    pilot = np.zeros(3)
    noise = np.zeros((T, 3))
    ra = data_cfg["random_action"]
    if mode == "random_action" and ra["spectrum"] == "coloured":
        open_actions = _coloured_commands(rng, T, int(ra["block"]), float(ra["spread"]), float(ra["beta"]))
    elif mode == "random_action":
        open_actions = _piecewise_constant(rng, T, 1.0 / rng.uniform(*ra["hold"]), -1.0, 1.0)
    elif mode == "push_and_coast":
        open_actions = _push_and_coast(rng, T, boat)
    elif mode in CLOSED_LOOP:
        if mode == "goal_seeking":
            goals = rng.uniform(GOAL_MARGIN, WORKSPACE - GOAL_MARGIN, (N_GOALS, 2))
        else:
            goals = _route(rng)
        pilot = np.array([rng.uniform(0.5, 1.0), rng.uniform(1.0, 3.0), rng.uniform(*data_cfg["pilot"]["noise"])])
        noise = _ou_noise(rng, T, float(data_cfg["pilot"]["theta"]))
    open_actions = np.clip(open_actions, -1.0, 1.0)
    if boat == "twin":
        open_actions[:, 2] = 0.0
    return EpisodeSpec(split, int(index), int_seed_for(seed, "episode", split, int(index)), boat, mode, params, flow,
                       state0, open_actions, goals, pilot, noise)


_BINV = {b: np.linalg.pinv(MORPHOLOGIES[b].B) for b in BOATS}


def pilot_actions(S: np.ndarray, goal: np.ndarray, pilot: np.ndarray, is_twin: np.ndarray) -> np.ndarray:
    """Closed-loop pilot commands (3, n) for states S (9, n) toward goals (2, n).

    pilot (3, n): cruise command, heading gain, (noise added by the caller).
    Twin: surge command ``cruise * clip(d, 0, 1) * max(cos e, 0)`` with d the
    distance and e the heading error to the goal, and differential thrust
    ``clip(k e - 0.5 r)``.  Triangle: a desired body-frame velocity toward the goal
    (speed ``cruise * min(d, 1)``), a surge/sway command proportional to the
    velocity error, the same heading law, allocated through B^+.
    """
    x, y, psi, u, v, r = S[:6]
    dx, dy = goal[0] - x, goal[1] - y
    d = np.hypot(dx, dy)
    c, s = np.cos(psi), np.sin(psi)
    e = np.angle(np.exp(1j * (np.arctan2(dy, dx) - psi)))
    cruise, gain = pilot[0], pilot[1]
    turn = np.clip(gain * e - 0.5 * r, -1.0, 1.0)
    # twin: differential thrust (port index 0, starboard index 1)
    fwd = cruise * np.clip(d, 0.0, 1.0) * np.maximum(np.cos(e), 0.0)
    twin = np.stack([fwd - turn, fwd + turn, np.zeros_like(fwd)])
    # triangle: body-frame velocity tracking through the allocation pseudo-inverse
    speed = cruise * np.minimum(d, 1.0) / np.maximum(d, 1e-9)
    bu, bv = speed * (dx * c + dy * s), speed * (-dx * s + dy * c)
    wrench = np.stack([2.0 * (bu - u), 2.0 * (bv - v), turn])
    tri = _BINV["triangle"] @ wrench
    return np.clip(np.where(is_twin, twin, tri), -1.0, 1.0)


def simulate(specs: list[EpisodeSpec], dt: float, substeps: int) -> dict[str, np.ndarray]:
    """Simulate episodes in one batch: states (n, T+1, 9), actions (n, T, 3), local_flow (n, T+1, 2).

    Every step is one vectorized call over all vehicles; closed-loop pilots
    are evaluated for the whole batch and selected per episode by mode.
    """
    n = len(specs)
    T = specs[0].open_actions.shape[0]
    if any(s.open_actions.shape[0] != T for s in specs):
        raise ValueError("all episodes of a batch must have the same number of steps")
    dyn = Dynamics([s.boat for s in specs], np.stack([s.params.values for s in specs]), [s.flow for s in specs],
                   dt, substeps)
    specs = [specs[i] for i in dyn.order]  # the simulator's internal order (sorted by flow family)
    flows = dyn.flow
    open_a = np.ascontiguousarray(np.stack([s.open_actions for s in specs]).transpose(1, 2, 0))  # (T, 3, n)
    noise = np.ascontiguousarray(np.stack([s.noise for s in specs]).transpose(1, 2, 0))  # (T, 3, n)
    goals = np.stack([s.goals for s in specs])  # (n, G, 2)
    pilot = np.stack([s.pilot for s in specs]).T  # (3, n)
    closed = np.array([s.mode in CLOSED_LOOP for s in specs])
    is_twin = np.array([s.boat == "twin" for s in specs])
    rows = np.arange(n)
    gi = np.zeros(n, dtype=np.int64)

    S_all = np.empty((T + 1, n, STATE_DIM))
    A_all = np.empty((T, n, 3))
    W_all = np.empty((T + 1, n, 2))
    S = np.ascontiguousarray(np.stack([s.state0 for s in specs]).T)
    S_all[0] = S.T
    W_all[0] = np.stack(flows.evaluate(S[0], S[1]), -1)
    for t in range(T):
        goal = goals[rows, gi % N_GOALS].T  # (2, n)
        gi = gi + (np.hypot(goal[0] - S[0], goal[1] - S[1]) < REACH)
        goal = goals[rows, gi % N_GOALS].T
        a = pilot_actions(S, goal, pilot, is_twin) + pilot[2] * noise[t]
        a = np.where(closed, np.clip(a, -1.0, 1.0), open_a[t])
        a[2] = np.where(is_twin, 0.0, a[2])
        A_all[t] = a.T
        S = dyn.step_internal(S, a)
        S_all[t + 1] = S.T
        W_all[t + 1] = np.stack(flows.evaluate(S[0], S[1]), -1)
    inv = dyn.inverse
    return {
        "states": S_all.transpose(1, 0, 2)[inv],
        "actions": A_all.transpose(1, 0, 2)[inv],
        "local_flow": W_all.transpose(1, 0, 2)[inv],
    }
