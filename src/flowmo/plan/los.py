"""Line-of-sight reference controllers (Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control).

All four read the true pose (never images), vectorized over episodes, and
share one guidance law: on the active segment from ``a`` (previous goal or
start) to the goal ``b`` with path angle alpha and cross-track error e, the
desired course is chi_d = alpha - atan((e + kappa e_int) / Delta) (lookahead
Delta = 1 m); within Delta of the goal, or once past the point Delta
before it along the segment, the boat aims straight at it.  The surge
command is the boat's cruise command far from the goal and falls in
proportion to the distance within the boat's slow-down radius (the twin,
which overshoots waypoints it meets at speed because it can neither brake
sideways nor turn on the spot, slows over a longer one), so near a goal a
current the command cannot overcome holds the boat off it (a P law's
steady-state error).  The triangle, fully actuated, can also correct its
cross-track error through sway, with or without a flow estimate.  A PD (PID)
heading law gives the yaw command, bounded by the boat's turn limit.  The
twin boat turns by differential thrust and can only correct drift by heading
off its course; the triangle allocates [surge, sway, yaw] through B^-1 and
can push sideways.

* ``noflow_los``: heading = course, no drift term, no integral action: it
  ignores ambient transport.
* ``pid_los``: integral LOS (kappa > 0 on the cross-track error), PID
  heading control, and integral action on the surge command (the distance
  to the goal integrated while the boat is not closing on it, leaking away
  while it is): drift is corrected by feedback only.
* ``estimator_los``: a current estimate from the recent pose history, after
  Belleter et al.'s observer: the low-passed ground velocity (differenced
  poses) minus the water-relative surge velocity of a nominal surge model
  driven by the boat's own commands (sway through water taken as small).
  It is compensated in guidance by the velocity triangle: the twin heads
  and thrusts along the water-relative velocity that, added to the current,
  gives the desired ground velocity along the course; the triangle keeps its
  heading on the course, adds the along-course part to its surge and pushes
  sideways against the rest.
* ``oracle_los``: the same compensation with the simulator's true local
  flow at the vehicle: a privileged diagnostic.

Velocities and yaw rate are estimated by differencing successive poses.  The
gains were calibrated against the paper's LOS block (``paper/PROTOCOL.md``
section 15, ``flowmo calibrate-los``); the details the paper does not
state and that shape its energy and steps are settings, ``plan.los``
(``LOSSettings``), each the same for every controller of a boat.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flowmo.names import LOS_METHODS
from flowmo.plan.tasks import GOAL_RADIUS
from flowmo.sim.vehicles import MORPHOLOGIES, forward_force

LOOKAHEAD = 1.0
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


@dataclass(frozen=True)
class LOSSettings:
    """The LOS controllers' details the paper does not state (``plan.los``), each the same for every LOS
    controller of a boat: ``cruise`` (the surge command held far from the goal) and ``slow_radius`` (within
    it, the command falls in proportion to the distance to the goal [m]) per boat; for the triangle,
    ``cross_track_sway``, the sideways force per m of cross-track error (every controller; the
    flow-compensating ones add their current term on top), and ``cross_track_damping``, per m/s of the
    cross-track velocity; ``turn_limit`` per boat, the largest yaw command of the heading law (the twin's
    differential thrust, the triangle's yaw wrench), 1 for both where not given."""

    cruise: dict
    slow_radius: dict
    cross_track_sway: float = 0.0
    cross_track_damping: float = 0.0
    turn_limit: dict | None = None

    @classmethod
    def from_config(cls, section: dict) -> LOSSettings:
        """From a ``plan.los`` config section."""
        return cls(dict(section["cruise"]), dict(section["slow_radius"]), float(section["cross_track_sway"]),
                   float(section["cross_track_damping"]), dict(section["turn_limit"]))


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

    def __init__(self, method: str, boats, dt: float, settings: LOSSettings):
        if method not in LOS_METHODS:
            raise ValueError(f"unknown LOS method {method!r}; expected one of {LOS_METHODS}")
        self.method = method
        self.twin = np.array([b == "twin" for b in boats])
        self.slow = np.array([settings.slow_radius[b] for b in boats], dtype=np.float64)
        self.cruise = np.array([settings.cruise[b] for b in boats], dtype=np.float64)
        limit = settings.turn_limit or {}
        self.turn_limit = np.array([limit.get(b, 1.0) for b in boats], dtype=np.float64)
        self.k_cross = np.where(self.twin, 0.0, settings.cross_track_sway)  # the twin cannot push sideways
        self.d_cross = np.where(self.twin, 0.0, settings.cross_track_damping)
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
        speed = np.clip(self.cruise * (dist / self.slow), MIN_SPEED, self.cruise)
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
        # the triangle's cross-track feedback through sway, on the segment (not while it aims at the goal):
        # the world-frame push -k e - d de/dt along the segment's left normal, in the body frame
        normal = np.stack([-np.sin(alpha), np.cos(alpha)], -1)
        e_rate = (self.v_ground * normal).sum(-1)
        off = direct | ((self.k_cross == 0) & (self.d_cross == 0))  # +0.0 exactly where there is no feedback
        push = np.where(off, 0.0, -self.k_cross * e - self.d_cross * e_rate)
        sway = push * np.cos(psi - alpha)
        if drift is not None:  # the velocity triangle: water-relative velocity = desired ground velocity - current
            course = np.stack([np.cos(chi), np.sin(chi)], -1)
            v_water = nominal_speed(speed, self.k)[:, None] * course - drift
            psi_d = np.where(self.twin, np.arctan2(v_water[:, 1], v_water[:, 0]), chi)
            along_heading = (v_water * np.stack([np.cos(psi_d), np.sin(psi_d)], -1)).sum(-1)
            speed = np.clip(nominal_command(along_heading, self.k), 0.0, 1.0)
            # triangle: push against the current's component across the heading
            sway = sway - K_SWAY * (-drift[:, 0] * np.sin(psi) + drift[:, 1] * np.cos(psi))
        e_psi = _wrap(psi_d - psi)
        if pid:
            small = np.abs(e_psi) < INTEGRATE_BELOW
            self.psi_int = np.clip(self.psi_int + np.where(small, e_psi, 0.0) * self.dt, -2.0, 2.0)
        turn = np.clip(KP * e_psi - KD * self.r_est + (KI * self.psi_int if pid else 0.0), -self.turn_limit,
                       self.turn_limit)
        fwd = speed * np.maximum(np.cos(e_psi), 0.0)
        self.fwd = fwd

        twin_cmd = np.stack([fwd - turn, fwd + turn, np.zeros_like(fwd)], -1)
        wrench = np.stack([TRIANGLE_SURGE * fwd, sway, TRIANGLE_YAW * turn], -1)
        tri_cmd = wrench @ _BINV.T
        tri_cmd = tri_cmd / np.maximum(1.0, np.abs(tri_cmd).max(axis=1, keepdims=True))
        return np.clip(np.where(self.twin[:, None], twin_cmd, tri_cmd), -1.0, 1.0)
