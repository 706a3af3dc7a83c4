"""The two boat morphologies and their randomized physical parameters.

Paper: "Environment, Vehicles, and Tasks" / "Vehicles and tasks".

Body frame: x forward (surge), y to port (sway), yaw counter-clockwise.  A
thruster i at body position (lx_i, ly_i) pushing along body angle alpha_i with
force f_i contributes

    X = f_i cos(alpha_i),  Y = f_i sin(alpha_i),  N = f_i (lx_i sin(alpha_i) - ly_i cos(alpha_i)),

so the generalized force is tau = B f with B the 3x3 thrust configuration
matrix below (one column per thruster).

* ``twin``: two aft thrusters pushing along the hull (alpha = 0), port (index 0)
  and starboard (index 1).  B has a zero sway row and a zero third column:
  the boat is underactuated, turns by differential thrust and cannot push
  sideways; action[2] is ignored.
* ``triangle``: a triangular hull with a thruster at each corner: two aft
  thrusters splayed outward by 20 degrees and a bow thruster pushing to port.
  B is full rank, so its allocation spans surge, sway and yaw.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from flowmo.names import BOATS

#: Physical parameters sampled per episode, in the order of ``VehicleParams.values``.
#: mass [kg]; inertia: yaw moment of inertia [kg m^2]; X_u, X_uu: linear and
#: quadratic surge drag; Y_v, Y_vv: sway drag; N_r, N_rr: yaw drag; thrust:
#: force of one thruster at command 1 [N] (the thrust scale); tau: actuator
#: time constant [s].
PARAM_NAMES = ("mass", "inertia", "X_u", "X_uu", "Y_v", "Y_vv", "N_r", "N_rr", "thrust", "tau")


@dataclass(frozen=True)
class Morphology:
    """Fixed geometry of one boat: hull polygon, heading mark and thrusters."""

    name: str
    hull: np.ndarray  # (V, 2) convex polygon, counter-clockwise, body frame [m]
    bow_cut: float  # body x beyond which the hull is painted as the heading mark (0: the bow half, PROTOCOL 7)
    thruster_pos: np.ndarray  # (3, 2) body positions
    thruster_angle: np.ndarray  # (3,) body thrust directions [rad]
    active: np.ndarray  # (3,) 1.0 for a thruster that exists

    @property
    def B(self) -> np.ndarray:
        """Thrust configuration matrix (3, 3): tau = B @ f."""
        lx, ly = self.thruster_pos[:, 0], self.thruster_pos[:, 1]
        c, s = np.cos(self.thruster_angle), np.sin(self.thruster_angle)
        return np.stack([c, s, lx * s - ly * c]) * self.active[None, :]

    @property
    def radius(self) -> float:
        """Radius of the hull's bounding circle about the body origin [m]."""
        return float(np.max(np.hypot(self.hull[:, 0], self.hull[:, 1])))


_SPLAY = np.deg2rad(20.0)

MORPHOLOGIES = {
    "twin": Morphology(
        name="twin",
        hull=np.array([[0.35, 0.0], [0.15, 0.15], [-0.35, 0.15], [-0.35, -0.15], [0.15, -0.15]]),
        bow_cut=0.0,
        thruster_pos=np.array([[-0.35, 0.10], [-0.35, -0.10], [0.0, 0.0]]),
        thruster_angle=np.array([0.0, 0.0, 0.0]),
        active=np.array([1.0, 1.0, 0.0]),
    ),
    "triangle": Morphology(
        name="triangle",
        hull=np.array([[0.40, 0.0], [-0.25, 0.30], [-0.25, -0.30]]),
        bow_cut=0.0,
        thruster_pos=np.array([[-0.25, 0.20], [-0.25, -0.20], [0.30, 0.0]]),
        thruster_angle=np.array([_SPLAY, -_SPLAY, np.pi / 2]),
        active=np.array([1.0, 1.0, 1.0]),
    ),
}


@dataclass(frozen=True)
class VehicleParams:
    """One boat's sampled physical parameters (``values`` follows PARAM_NAMES)."""

    boat: str
    values: np.ndarray

    def __post_init__(self):
        if self.boat not in MORPHOLOGIES:
            raise ValueError(f"unknown boat {self.boat!r}; expected one of {BOATS}")
        v = np.asarray(self.values, dtype=np.float64)
        if v.shape != (len(PARAM_NAMES),) or not np.all(np.isfinite(v)) or np.any(v <= 0):
            raise ValueError(f"vehicle parameters must be {len(PARAM_NAMES)} positive finite numbers, got {v}")
        object.__setattr__(self, "values", v)

    def __getitem__(self, name: str) -> float:
        return float(self.values[PARAM_NAMES.index(name)])


def sample_vehicle(boat: str, rng: np.random.Generator, cfg: dict | None = None) -> VehicleParams:
    """Draw one boat's physical parameters, each uniform in its config range.

    ``cfg`` is the ``sim.boats`` section of the config (None: the default profile's).
    """
    if boat not in MORPHOLOGIES:
        raise ValueError(f"unknown boat {boat!r}; expected one of {BOATS}")
    if cfg is None:
        from flowmo.config import default_config

        cfg = default_config()["sim"]["boats"]
    ranges = np.array([cfg[boat][k] for k in PARAM_NAMES], dtype=np.float64)
    return VehicleParams(boat, rng.uniform(ranges[:, 0], ranges[:, 1]))


def forward_force(boat: str, thrust: np.ndarray | float) -> np.ndarray:
    """Largest steady surge force with zero net sway force and yaw moment [N]."""
    m = MORPHOLOGIES[boat]
    return np.asarray(thrust) * float(np.sum(m.active * np.maximum(np.cos(m.thruster_angle), 0.0)))


def top_speed(boat: str, params: np.ndarray) -> np.ndarray:
    """Steady top surge speed in still water [m/s]: X_u U + X_uu U^2 = forward force.

    ``params``: (..., len(PARAM_NAMES)) array of parameter values.
    """
    p = np.asarray(params, dtype=np.float64)
    a, b = p[..., PARAM_NAMES.index("X_uu")], p[..., PARAM_NAMES.index("X_u")]
    f = forward_force(boat, p[..., PARAM_NAMES.index("thrust")])
    return (-b + np.sqrt(b * b + 4 * a * f)) / (2 * a)
