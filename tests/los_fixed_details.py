"""The LOS controllers as they were while their unstated details were constants of ``flowmo.plan.los`` (cruise
command 1 for both boats, slow-down radii 8 m for the twin and 1.5 m for the triangle, no cross-track sway):
kept unchanged as the oracle of the test that ``plan.los`` at those values gives the same commands, bit for
bit. Not used by the package.
"""

from __future__ import annotations

import numpy as np

from flowmo.names import LOS_METHODS
from flowmo.plan.tasks import GOAL_RADIUS
from flowmo.sim.vehicles import MORPHOLOGIES, forward_force

LOOKAHEAD = 1.0
SLOW_RADIUS = {"twin": 8.0, "triangle": 1.5}  # surge falls off in proportion to the goal distance within it [m]
MIN_SPEED = 0.15  # smallest surge command short of a goal
KP, KD, KI = 1.5, 0.8, 0.05  # heading law (KI for pid_los only)
KAPPA = 0.05  # integral LOS gain (pid_los)
INTEGRATE_BELOW = 0.3  # pid_los integrates the heading error only when it is this small [rad] (anti-windup)
KI_SURGE = 0.6  # pid_los: surge integral gain [1/(m s)] on the goal distance while not closing on the goal
CLOSING = 0.05  # ... "closing": the distance falls faster than this [m/s]
SURGE_LEAK = 6.0  # ... while closing, the surge integral leaks away with this time constant [s]
K_SWAY = 2.0  # triangle sideways-force gain per m/s of current across the heading
EMA = 0.1  # smoothing of the current estimate per step
#: Nominal surge model of the estimator and of the compensation (the centres of the default profile's
#: parameter ranges): m du/dt = F_N k c - X_u u - X_uu u|u|, with k the forward force per unit command
#: in units of one thruster's thrust (twin: its two aft thrusters; triangle: the allocation's surge gain).
NOMINAL = {"mass": 11.0, "X_u": 3.0, "X_uu": 4.5, "thrust": 3.25}
TRIANGLE_SURGE, TRIANGLE_YAW = 1.8, 0.5  # the triangle's wrench [surge, sway, yaw] per unit command
FORWARD_GAIN = {"twin": float(forward_force("twin", 1.0)), "triangle": TRIANGLE_SURGE}
_BINV = np.linalg.inv(MORPHOLOGIES["triangle"].B)


def _wrap(a):
    return np.angle(np.exp(1j * a))


def nominal_speed(command, k):
    """Steady surge speed [m/s] of the nominal boat at forward ``command`` (forward force gain ``k``)."""
    a, b, f = NOMINAL["X_uu"], NOMINAL["X_u"], NOMINAL["thrust"] * k * np.maximum(command, 0.0)
    return (-b + np.sqrt(b * b + 4 * a * f)) / (2 * a)


def nominal_command(speed, k):
    """The forward command that holds the nominal boat at surge ``speed`` (the inverse of nominal_speed)."""
    u = np.maximum(speed, 0.0)
    return (NOMINAL["X_u"] * u + NOMINAL["X_uu"] * u * u) / (NOMINAL["thrust"] * k)


class LOSController:
    """One LOS method for n episodes; ``act`` maps true poses to (n, 3) thruster commands."""

    def __init__(self, method: str, boats, dt: float):
        if method not in LOS_METHODS:
            raise ValueError(f"unknown LOS method {method!r}; expected one of {LOS_METHODS}")
        self.method = method
        self.twin = np.array([b == "twin" for b in boats])
        self.slow = np.array([SLOW_RADIUS[b] for b in boats])
        self.k = np.array([FORWARD_GAIN[b] for b in boats])
        self.dt = float(dt)
        n = len(boats)
        self.prev = None
        self.v_ground = np.zeros((n, 2))
        self.r_est = np.zeros(n)
        self.current = np.zeros((n, 2))
        self.u_model = np.zeros(n)  # nominal surge speed through water under the commands given
        self.fwd = np.zeros(n)  # last forward command
        self.e_int = np.zeros(n)
        self.psi_int = np.zeros(n)
        self.surge_int = np.zeros(n)
        self.last_dist = None
        self.last_goal = None

    def _differences(self, pose):
        """Ground velocity (low-passed) and yaw rate from successive poses."""
        if self.prev is not None:
            v = (pose[:, :2] - self.prev[:, :2]) / self.dt
            self.v_ground = 0.5 * self.v_ground + 0.5 * v
            self.r_est = _wrap(pose[:, 2] - self.prev[:, 2]) / self.dt
        self.prev = pose.copy()

    def _estimate_current(self, pose):
        """The current estimate: ground velocity minus the nominal model's water-relative velocity, low-passed."""
        u = self.u_model
        force = NOMINAL["thrust"] * self.k * self.fwd
        self.u_model = u + self.dt * (force - NOMINAL["X_u"] * u - NOMINAL["X_uu"] * u * np.abs(u)) / NOMINAL["mass"]
        h = np.stack([np.cos(pose[:, 2]), np.sin(pose[:, 2])], -1)
        residual = self.v_ground - self.u_model[:, None] * h
        self.current = (1 - EMA) * self.current + EMA * residual

    def act(self, pose: np.ndarray, segment_start: np.ndarray, goal: np.ndarray, flow: np.ndarray | None = None):
        """Commands (n, 3) from true poses (n, 3) and the active segments (``flow``: oracle_los only)."""
        if self.method == "oracle_los" and flow is None:
            raise ValueError("oracle_los needs the true local flow")
        self._differences(pose)
        if self.method == "estimator_los":
            self._estimate_current(pose)
        x, y, psi = pose[:, 0], pose[:, 1], pose[:, 2]
        d_vec = goal - pose[:, :2]
        dist = np.linalg.norm(d_vec, axis=1)
        seg = goal - segment_start
        alpha = np.arctan2(seg[:, 1], seg[:, 0])
        e = -(x - segment_start[:, 0]) * np.sin(alpha) + (y - segment_start[:, 1]) * np.cos(alpha)
        new_segment = np.ones(len(e), dtype=bool) if self.last_goal is None else np.any(goal != self.last_goal, axis=1)
        self.last_goal = goal.copy()
        pid = self.method == "pid_los"
        if pid:
            self.e_int = np.where(new_segment, 0.0, np.clip(self.e_int + e * self.dt, -3.0, 3.0))
            self.psi_int = np.where(new_segment, 0.0, self.psi_int)
        chi = alpha - np.arctan((e + (KAPPA * self.e_int if pid else 0.0)) / LOOKAHEAD)
        # aim straight at the goal near it, or once past it along the segment (LOS on the infinite line
        # would carry the boat on beyond the goal)
        along = (x - segment_start[:, 0]) * np.cos(alpha) + (y - segment_start[:, 1]) * np.sin(alpha)
        direct = (dist < LOOKAHEAD) | (along > np.linalg.norm(seg, axis=1) - LOOKAHEAD)
        chi = np.where(direct, np.arctan2(d_vec[:, 1], d_vec[:, 0]), chi)
        speed = np.clip(dist / self.slow, MIN_SPEED, 1.0)
        if pid:  # integral action on the surge: push on while the boat is held off the goal
            closing = np.zeros(len(e), dtype=bool) if self.last_dist is None else \
                (self.last_dist - dist) / self.dt > CLOSING
            held_off = (dist < self.slow) & (dist > GOAL_RADIUS)
            grow = self.surge_int + KI_SURGE * np.where(held_off, dist, 0.0) * self.dt
            leak = self.surge_int * (1 - self.dt / SURGE_LEAK)
            self.surge_int = np.where(closing | ~held_off, leak, np.clip(grow, 0.0, 0.8))
            self.surge_int = np.where(new_segment | (dist < GOAL_RADIUS), 0.0, self.surge_int)
            speed = np.minimum(speed + self.surge_int, 1.0)
        self.last_dist = dist

        drift = {"estimator_los": self.current, "oracle_los": flow}.get(self.method)
        psi_d = chi
        sway = np.zeros(len(e))
        if drift is not None:  # the velocity triangle: water-relative velocity = desired ground velocity - current
            course = np.stack([np.cos(chi), np.sin(chi)], -1)
            v_water = nominal_speed(speed, self.k)[:, None] * course - drift
            psi_d = np.where(self.twin, np.arctan2(v_water[:, 1], v_water[:, 0]), chi)
            along_heading = (v_water * np.stack([np.cos(psi_d), np.sin(psi_d)], -1)).sum(-1)
            speed = np.clip(nominal_command(along_heading, self.k), 0.0, 1.0)
            # triangle: push against the current's component across the heading
            sway = -K_SWAY * (-drift[:, 0] * np.sin(psi) + drift[:, 1] * np.cos(psi))
        e_psi = _wrap(psi_d - psi)
        if pid:
            small = np.abs(e_psi) < INTEGRATE_BELOW
            self.psi_int = np.clip(self.psi_int + np.where(small, e_psi, 0.0) * self.dt, -2.0, 2.0)
        turn = np.clip(KP * e_psi - KD * self.r_est + (KI * self.psi_int if pid else 0.0), -1, 1)
        fwd = speed * np.maximum(np.cos(e_psi), 0.0)
        self.fwd = fwd

        twin_cmd = np.stack([fwd - turn, fwd + turn, np.zeros_like(fwd)], -1)
        wrench = np.stack([TRIANGLE_SURGE * fwd, sway, TRIANGLE_YAW * turn], -1)
        tri_cmd = wrench @ _BINV.T
        tri_cmd = tri_cmd / np.maximum(1.0, np.abs(tri_cmd).max(axis=1, keepdims=True))
        return np.clip(np.where(self.twin[:, None], twin_cmd, tri_cmd), -1.0, 1.0)
