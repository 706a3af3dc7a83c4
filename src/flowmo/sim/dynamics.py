"""Batched 3-DOF surface-vehicle dynamics with fixed-step RK4 (paper: "Environment, Vehicles, and Tasks").

State s = [x, y, psi, u, v, r, f1, f2, f3]: world position [m] and heading
[rad], body-frame surge and sway velocity [m/s] and yaw rate [rad/s] (over
ground), and the lagged force of each thruster [N].  With c = cos psi,
s = sin psi, the local flow V(x, y) seen in the body frame,
u_c = V_x c + V_y s, v_c = -V_x s + V_y c, and the flow-relative velocity
u_r = u - u_c, v_r = v - v_c (Fossen's irrotational-current model without
added mass):

    x' = u c - v s,   y' = u s + v c,   psi' = r
    m (u' - v r) = X_thr - (X_u + X_uu |u_r|) u_r
    m (v' + u r) = Y_thr - (Y_v + Y_vv |v_r|) v_r
    I_z r'       = N_thr - (N_r + N_rr |r|) r
    f_i'         = (thrust * a_i - f_i) / tau          (first-order actuator lag)

with (X_thr, Y_thr, N_thr) = B f from the morphology's thruster geometry
(``flowmo.sim.vehicles``).  The -v r and u r terms are the rigid-body Coriolis
terms; they do no work, so without thrust and flow the kinetic energy
m (u^2 + v^2)/2 + I_z r^2/2 only decreases.  Commands a are clipped to
[-1, 1] and held constant over a control step of length ``dt``, integrated
by ``substeps`` classical RK4 steps.

Workspace boundary: an inelastic wall.  After every RK4 step a vehicle whose
centre left [0, 10]^2 is put back on the wall and the world-frame velocity
component pointing out of the workspace is removed (the tangential part and
the yaw rate are kept).
"""

from __future__ import annotations

import sys
from collections.abc import Sequence

import numpy as np

from flowmo.sim import fastmath
from flowmo.sim.flows import FLOW_FAMILIES, Flow, FlowBatch
from flowmo.sim.vehicles import BOATS, MORPHOLOGIES, PARAM_NAMES, VehicleParams

WORKSPACE = 10.0
STATE_NAMES = ("x", "y", "psi", "u", "v", "r", "f1", "f2", "f3")
STATE_DIM = len(STATE_NAMES)
ACTION_DIM = 3


class Dynamics:
    """The model for a batch of n vehicles, each with its own boat, parameters and flow.

    Internally states are kept as (9, n) so that each state variable is one
    contiguous vector; ``step`` and ``rollout`` take and return the (n, 9) layout.
    """

    def __init__(self, boats: Sequence[str], params: np.ndarray, flows, dt: float, substeps: int):
        params = np.asarray(params, dtype=np.float64)
        n = len(boats)
        if params.shape != (n, len(PARAM_NAMES)):
            raise ValueError(f"params must have shape ({n}, {len(PARAM_NAMES)}), got {params.shape}")
        unknown = set(boats) - set(BOATS)
        if unknown:
            raise ValueError(f"unknown boat(s) {sorted(unknown)}; expected {BOATS}")
        if not (dt > 0 and int(substeps) == substeps and substeps >= 1):
            raise ValueError(f"need dt > 0 and an integer substeps >= 1, got dt={dt}, substeps={substeps}")
        self.n, self.dt, self.substeps = n, float(dt), int(substeps)
        flows = list(flows.flows) if isinstance(flows, FlowBatch) else list(flows)
        if len(flows) != n:
            raise ValueError(f"{len(flows)} flows for {n} vehicles")
        # Vehicles are kept sorted by flow family, so that each family's flow is
        # evaluated on a contiguous slice; ``order`` maps internal to caller order.
        self.order = np.argsort([FLOW_FAMILIES.index(f.family) for f in flows], kind="stable")
        self.inverse = np.argsort(self.order)
        boats = [boats[i] for i in self.order]
        params = params[self.order]
        self.flow = FlowBatch([flows[i] for i in self.order])
        p = {k: params[:, i].copy() for i, k in enumerate(PARAM_NAMES)}
        self.inv_inertia = np.stack([1.0 / p["mass"], 1.0 / p["mass"], 1.0 / p["inertia"]])  # (3, n)
        self.drag_lin = np.stack([p["X_u"], p["Y_v"], p["N_r"]])  # (3, n)
        self.drag_quad = np.stack([p["X_uu"], p["Y_vv"], p["N_rr"]])  # (3, n)
        self.inv_tau = 1.0 / p["tau"]
        self.B = np.stack([MORPHOLOGIES[b].B for b in boats], axis=-1) if n else np.zeros((3, 3, 0))  # (3, 3, n)
        active = np.stack([MORPHOLOGIES[b].active for b in boats]) if n else np.zeros((0, 3))
        self.force_scale = (active * p["thrust"][:, None]).T.copy()  # (3, n): commanded force per unit command

    def derivative(self, S: np.ndarray, F: np.ndarray) -> np.ndarray:
        """ds/dt (9, n) at state S (9, n) with commanded thruster forces F (3, n)."""
        psi, u, v, r = S[2], S[3], S[4], S[5]
        c, s = fastmath.cos(psi), fastmath.sin(psi)
        wx, wy = self.flow.evaluate(S[0], S[1])
        rel = S[3:6].copy()  # flow-relative (u_r, v_r, r)
        rel[0] -= wx * c + wy * s
        rel[1] -= wy * c - wx * s
        drag = (self.drag_lin + self.drag_quad * np.abs(rel)) * rel
        wrench = np.einsum("ijn,jn->in", self.B, S[6:9])
        out = np.empty_like(S)
        out[0] = u * c - v * s
        out[1] = u * s + v * c
        out[2] = r
        np.multiply(wrench - drag, self.inv_inertia, out=out[3:6])
        out[3] += v * r
        out[4] -= u * r
        np.multiply(F - S[6:9], self.inv_tau, out=out[6:9])
        return out

    def _rk4(self, S: np.ndarray, F: np.ndarray, h: float) -> np.ndarray:
        k1 = self.derivative(S, F)
        k2 = self.derivative(S + (0.5 * h) * k1, F)
        k3 = self.derivative(S + (0.5 * h) * k2, F)
        k4 = self.derivative(S + h * k3, F)
        return S + (h / 6.0) * (k1 + 2.0 * (k2 + k3) + k4)

    @staticmethod
    def _wall(S: np.ndarray) -> np.ndarray:
        x, y = S[0], S[1]
        lo_x, hi_x, lo_y, hi_y = x < 0.0, x > WORKSPACE, y < 0.0, y > WORKSPACE
        if not (lo_x.any() or hi_x.any() or lo_y.any() or hi_y.any()):
            return S
        c, s = fastmath.cos(S[2]), fastmath.sin(S[2])
        vx = S[3] * c - S[4] * s
        vy = S[3] * s + S[4] * c
        vx = np.where(lo_x, np.maximum(vx, 0.0), np.where(hi_x, np.minimum(vx, 0.0), vx))
        vy = np.where(lo_y, np.maximum(vy, 0.0), np.where(hi_y, np.minimum(vy, 0.0), vy))
        S = S.copy()
        S[0] = np.clip(x, 0.0, WORKSPACE)
        S[1] = np.clip(y, 0.0, WORKSPACE)
        S[3] = vx * c + vy * s
        S[4] = -vx * s + vy * c
        return S

    def step_internal(self, S: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Advance (9, n) states by one control step under (3, n) commands, both in internal order."""
        F = np.clip(actions, -1.0, 1.0) * self.force_scale
        h = self.dt / self.substeps
        for _ in range(self.substeps):
            S = self._wall(self._rk4(S, F, h))
        return S

    def step(self, states: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """Advance (n, 9) states by one control step under (n, 3) commands (caller order)."""
        o = self.order
        S = self.step_internal(np.ascontiguousarray(states[o].T), np.ascontiguousarray(actions[o].T))
        return S.T[self.inverse]

    def rollout(self, state0: np.ndarray, actions: np.ndarray) -> np.ndarray:
        """States (n, T+1, 9) from (n, 9) initial states under open-loop (n, T, 3) commands."""
        state0 = np.asarray(state0, dtype=np.float64)
        actions = np.asarray(actions, dtype=np.float64)
        T = actions.shape[1] if actions.ndim == 3 else -1
        if state0.shape != (self.n, STATE_DIM) or actions.shape != (self.n, T, ACTION_DIM):
            raise ValueError(f"expected state0 ({self.n}, 9) and actions ({self.n}, T, 3), "
                             f"got {state0.shape} and {actions.shape}")
        o = self.order
        out = np.empty((T + 1, self.n, STATE_DIM))
        out[0] = state0[o]
        S = np.ascontiguousarray(out[0].T)
        A = np.ascontiguousarray(actions[o].transpose(1, 2, 0))  # (T, 3, n)
        for t in range(T):
            S = self.step_internal(S, A[t])
            out[t + 1] = S.T
        return out.transpose(1, 0, 2)[self.inverse]


def _defaults(dt, substeps):
    if dt is None or substeps is None:
        from flowmo.config import default_config

        sim = default_config()["sim"]
        dt = sim["dt"] if dt is None else dt
        substeps = sim["substeps"] if substeps is None else substeps
    return dt, substeps


def rollout_batch(boats: Sequence[str], params: np.ndarray, flows: Sequence[Flow] | FlowBatch,
                  state0: np.ndarray, actions: np.ndarray, dt: float | None = None,
                  substeps: int | None = None) -> np.ndarray:
    """Batched rollout: n vehicles, (n, 9) initial states, (n, T, 3) actions -> (n, T+1, 9)."""
    dt, substeps = _defaults(dt, substeps)
    return Dynamics(list(boats), params, flows, dt, substeps).rollout(state0, actions)


def rollout(boat: str, params: VehicleParams, flow: Flow, state0, actions, dt: float | None = None,
            substeps: int | None = None) -> np.ndarray:
    """One vehicle: (9,) initial state and (T, 3) actions -> (T+1, 9) states (None: config default)."""
    if isinstance(params, VehicleParams):
        if params.boat != boat:
            raise ValueError(f"parameters were drawn for {params.boat!r}, not {boat!r}")
        params = params.values
    return rollout_batch([boat], np.asarray(params)[None], [flow], np.asarray(state0)[None],
                         np.asarray(actions)[None], dt, substeps)[0]


def pose_targets(states):
    """Normalized poses (..., 4) = (x/10, y/10, cos psi, sin psi) from states (..., >=3), a numpy array or a
    torch tensor (the batcher's gathers on a CUDA device), returned as the same kind. Torch is not imported
    here: a tensor can only come from a process that has imported it (the planner's ceiling over the true
    simulator never does)."""
    torch = sys.modules.get("torch")
    xp = torch if torch is not None and isinstance(states, torch.Tensor) else np
    return xp.stack([states[..., 0] / WORKSPACE, states[..., 1] / WORKSPACE,
                     xp.cos(states[..., 2]), xp.sin(states[..., 2])], -1)
