"""Line-of-sight reference controllers (Fossen, Handbook of Marine Craft Hydrodynamics and Motion Control).

All four read the true pose (never images), vectorized over episodes, and
share one guidance law: on the active segment from ``a`` (previous goal or
start) to the goal ``b`` with path angle alpha and cross-track error e, the
desired course is chi_d = alpha - atan((e + kappa e_int) / Delta) (lookahead
Delta = 1 m); within Delta of the goal, or once past the point Delta
before it along the segment, the boat aims straight at it.  The
surge command falls off within 1.5 m of every goal (the twin overshoots
corners at full speed); a PD (PID) heading law
gives the yaw command.  The twin boat turns by differential thrust and can
only correct drift by crabbing (heading off its course); the triangle
allocates [surge, sway, yaw] through B^-1 and can push sideways.

* ``noflow_los``: heading = course, no drift term, no integral action: it
  ignores ambient transport.
* ``pid_los``: integral LOS (kappa > 0 on the cross-track error) and PID
  heading control: drift is corrected by feedback only.
* ``estimator_los``: a current estimate from the recent pose history (the
  low-passed ground velocity across the heading, after Belleter et al.'s
  observer with sway through water taken as small) compensates: crab angle
  for the twin, a sideways force for the triangle.
* ``oracle_los``: the same compensation with the simulator's true local
  flow at the vehicle: a privileged diagnostic.

Velocities and yaw rate are estimated by differencing successive poses.
"""

from __future__ import annotations

import numpy as np

from flowmo.names import LOS_METHODS
from flowmo.sim.vehicles import MORPHOLOGIES

LOOKAHEAD = 1.0
SLOW_RADIUS = 1.5
KP, KD, KI = 1.5, 0.8, 0.05  # heading law (KI for pid_los only)
KAPPA = 0.1  # integral LOS gain (pid_los)
INTEGRATE_BELOW = 0.3  # pid_los integrates the heading error only when it is this small [rad] (anti-windup)
K_SWAY = 2.0  # triangle sideways-force gain per m/s of estimated current
EMA = 0.2  # smoothing of the current estimate per step
_BINV = np.linalg.inv(MORPHOLOGIES["triangle"].B)


def _wrap(a):
    return np.angle(np.exp(1j * a))


class LOSController:
    """One LOS method for n episodes; ``act`` maps true poses to (n, 3) thruster commands."""

    def __init__(self, method: str, boats, dt: float):
        if method not in LOS_METHODS:
            raise ValueError(f"unknown LOS method {method!r}; expected one of {LOS_METHODS}")
        self.method = method
        self.twin = np.array([b == "twin" for b in boats])
        self.dt = float(dt)
        n = len(boats)
        self.prev = None
        self.v_ground = np.zeros((n, 2))
        self.r_est = np.zeros(n)
        self.current = np.zeros((n, 2))
        self.e_int = np.zeros(n)
        self.psi_int = np.zeros(n)
        self.last_goal = None

    def _estimate(self, pose):
        if self.prev is not None:
            v = (pose[:, :2] - self.prev[:, :2]) / self.dt
            self.v_ground = 0.5 * self.v_ground + 0.5 * v
            self.r_est = _wrap(pose[:, 2] - self.prev[:, 2]) / self.dt
        self.prev = pose.copy()
        h = np.stack([np.cos(pose[:, 2]), np.sin(pose[:, 2])], -1)
        lateral = self.v_ground - (self.v_ground * h).sum(-1, keepdims=True) * h
        self.current = (1 - EMA) * self.current + EMA * lateral

    def act(self, pose: np.ndarray, segment_start: np.ndarray, goal: np.ndarray, flow: np.ndarray | None = None):
        """Commands (n, 3) from true poses (n, 3) and the active segments (``flow``: oracle_los only)."""
        if self.method == "oracle_los" and flow is None:
            raise ValueError("oracle_los needs the true local flow")
        self._estimate(pose)
        x, y, psi = pose[:, 0], pose[:, 1], pose[:, 2]
        d_vec = goal - pose[:, :2]
        dist = np.linalg.norm(d_vec, axis=1)
        seg = goal - segment_start
        alpha = np.arctan2(seg[:, 1], seg[:, 0])
        e = -(x - segment_start[:, 0]) * np.sin(alpha) + (y - segment_start[:, 1]) * np.cos(alpha)
        kappa = KAPPA if self.method == "pid_los" else 0.0
        if kappa:
            new_segment = np.zeros(len(e), dtype=bool) if self.last_goal is None else np.any(
                goal != self.last_goal, axis=1)
            self.e_int = np.where(new_segment, 0.0, np.clip(self.e_int + e * self.dt, -3.0, 3.0))
            self.psi_int = np.where(new_segment, 0.0, self.psi_int)
            self.last_goal = goal.copy()
        chi = alpha - np.arctan((e + kappa * self.e_int) / LOOKAHEAD)
        # aim straight at the goal near it, or once past it along the segment (LOS on the infinite line
        # would carry the boat on beyond the goal)
        along = (x - segment_start[:, 0]) * np.cos(alpha) + (y - segment_start[:, 1]) * np.sin(alpha)
        direct = (dist < LOOKAHEAD) | (along > np.linalg.norm(seg, axis=1) - LOOKAHEAD)
        chi = np.where(direct, np.arctan2(d_vec[:, 1], d_vec[:, 0]), chi)
        speed = np.clip(dist / SLOW_RADIUS, 0.15, 1.0)

        drift = {"estimator_los": self.current, "oracle_los": flow}.get(self.method)
        psi_d = chi
        if drift is not None:
            # twin: crab into the cross-course component of the current
            cross = -drift[:, 0] * np.sin(chi) + drift[:, 1] * np.cos(chi)
            crab = np.arcsin(np.clip(cross / np.maximum(0.6 * speed, 0.2), -0.8, 0.8))
            psi_d = np.where(self.twin, chi - crab, chi)
        e_psi = _wrap(psi_d - psi)
        if self.method == "pid_los":
            small = np.abs(e_psi) < INTEGRATE_BELOW
            self.psi_int = np.clip(self.psi_int + np.where(small, e_psi, 0.0) * self.dt, -2.0, 2.0)
        turn = np.clip(KP * e_psi - KD * self.r_est + (KI * self.psi_int if self.method == "pid_los" else 0.0), -1, 1)
        fwd = speed * np.maximum(np.cos(e_psi), 0.0)

        twin_cmd = np.stack([fwd - turn, fwd + turn, np.zeros_like(fwd)], -1)
        sway = np.zeros_like(fwd)
        if drift is not None:  # triangle: push against the current's component across the heading
            sway = -K_SWAY * (-drift[:, 0] * np.sin(psi) + drift[:, 1] * np.cos(psi))
        wrench = np.stack([1.8 * fwd, sway, 0.5 * turn], -1)
        tri_cmd = wrench @ _BINV.T
        tri_cmd = tri_cmd / np.maximum(1.0, np.abs(tri_cmd).max(axis=1, keepdims=True))
        return np.clip(np.where(self.twin[:, None], twin_cmd, tri_cmd), -1.0, 1.0)
