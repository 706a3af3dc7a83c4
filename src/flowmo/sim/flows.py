"""The ten static ambient flow families (paper: "Environment, Vehicles, and Tasks").

Every family maps world points p = (x, y) in the [0, 10]^2 workspace to a
time-invariant world velocity V(p) [m/s].  An instance is drawn by
``make_flow(family, rng, cfg)`` from the ``sim.flows`` config ranges; U below is
its characteristic speed, drawn from ``sim.flows.speed`` for every family
but ``none``.  The formula of each family is in its ``field`` docstring.

Solenoidal families (vortex, double_gyre, shear, random_fourier, and the
eddies of turbulent_patch) are written as the curl of a stream function, so
their divergence is exactly zero; source_sink, source_sink_pair and gradient
are compressible by construction (surface convergence and divergence).

Vectorization: ``field(p, x, y)`` broadcasts parameter arrays against the
coordinates.  For one instance, scalar parameters have shape () and modal
ones (K,), with x, y of any shape; for a batch of n instances of one family
(``FlowBatch``), parameters have shape (n,) and (n, K), with x, y of shape (n,).
Modal formulas index coordinates as ``x[..., None]``, which serves both.
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from dataclasses import field as dc_field

import numpy as np

from flowmo.names import FLOW_FAMILIES
from flowmo.sim import fastmath

CENTRE = 5.0  # workspace centre (both axes)


def _unit(angle):
    return np.cos(angle), np.sin(angle)


def _gauss_swirl(x, y, cx, cy, speed, radius):
    """Gaussian vortex: stream function psi = -U R exp((1 - rho^2/R^2)/2).

    V = (dpsi/dy, -dpsi/dx) = (U/R) exp((1 - rho^2/R^2)/2) (-dy, dx): tangential
    speed U (rho/R) exp((1 - rho^2/R^2)/2), peaking at U on the ring rho = R;
    counter-clockwise for U > 0.  Divergence-free.
    """
    dx, dy = x - cx, y - cy
    g = speed / radius * np.exp(0.5 * (1.0 - (dx * dx + dy * dy) / (radius * radius)))
    return -g * dy, g * dx


def _gauss_radial(x, y, cx, cy, speed, radius):
    """Regularized point source: V = (U/R) exp((1 - rho^2/R^2)/2) (dx, dy).

    Radial speed U (rho/R) exp((1 - rho^2/R^2)/2), peaking at U on rho = R;
    outward (source) for U > 0, inward (sink) for U < 0.
    """
    dx, dy = x - cx, y - cy
    g = speed / radius * np.exp(0.5 * (1.0 - (dx * dx + dy * dy) / (radius * radius)))
    return g * dx, g * dy


_GRID = np.stack(np.meshgrid(np.linspace(0.0, 10.0, 41), np.linspace(0.0, 10.0, 41)), -1)


def _peak_speed(field, p) -> float:
    """Peak speed of a field over a 41 x 41 grid of the workspace (for normalizing multi-mode fields)."""
    vx, vy = field(p, _GRID[..., 0], _GRID[..., 1])
    return float(np.max(np.hypot(vx, vy)))


ANGLES = ("angle", "rotation", "gradient_angle")  # parameters whose cosine and sine the fields use


def prepare(params: dict) -> dict:
    """Instance parameters plus what the fields derive from them once (cosine and sine of angles)."""
    out = dict(params)
    for k in ANGLES:
        if k in params:
            out[f"cos_{k}"], out[f"sin_{k}"] = np.cos(params[k]), np.sin(params[k])
    return out


def _sample_pole(rng, cfg, family):
    """Signed speed, centre and core radius of a one-pole family (vortex, source_sink)."""
    c = cfg[family]
    return {
        "speed": rng.choice([-1.0, 1.0]) * rng.uniform(*cfg["speed"]),
        "cx": rng.uniform(*c["centre"]),
        "cy": rng.uniform(*c["centre"]),
        "radius": rng.uniform(*c["core_radius"]),
    }


class FlowFamily:
    """One family: its instance sampler and its vectorized field (which takes ``prepare``d parameters)."""

    name: str = ""

    def sample(self, rng: np.random.Generator, cfg: dict) -> dict[str, np.ndarray]:
        raise NotImplementedError

    @staticmethod
    def field(p: dict, x, y):
        raise NotImplementedError


class NoFlow(FlowFamily):
    name = "none"

    def sample(self, rng, cfg):
        return {}

    @staticmethod
    def field(p, x, y):
        """V = 0."""
        z = np.zeros_like(np.asarray(x, dtype=np.float64))
        return z, z


class Uniform(FlowFamily):
    name = "uniform"

    def sample(self, rng, cfg):
        return {"speed": rng.uniform(*cfg["speed"]), "angle": rng.uniform(0.0, 2 * np.pi)}

    @staticmethod
    def field(p, x, y):
        """V = U (cos phi, sin phi) everywhere."""
        c, s = p["cos_angle"], p["sin_angle"]
        one = np.ones_like(np.asarray(x, dtype=np.float64))
        return p["speed"] * c * one, p["speed"] * s * one


class OnePole(FlowFamily):
    """A family with one pole at (cx, cy): signed peak speed U, core radius R (``_sample_pole``), and its
    field ``profile`` about the pole."""

    profile = None

    def sample(self, rng, cfg):
        return _sample_pole(rng, cfg, self.name)

    def field(self, p, x, y):
        """The family's ``profile`` (its class states the formula) about the instance's pole."""
        return self.profile(x, y, p["cx"], p["cy"], p["speed"], p["radius"])


class Vortex(OnePole):
    """Gaussian vortex about (cx, cy) with core radius R and signed peak speed U:
    V = (U/R) exp((1 - rho^2/R^2)/2) (-(y - cy), x - cx).  Divergence-free."""

    name, profile = "vortex", staticmethod(_gauss_swirl)


class DoubleGyre(FlowFamily):
    name = "double_gyre"

    def sample(self, rng, cfg):
        return {
            "speed": rng.choice([-1.0, 1.0]) * rng.uniform(*cfg["speed"]),
            "phase": rng.uniform(*cfg["double_gyre"]["phase"]),
            "rotation": float(rng.integers(0, 4)) * np.pi / 2,
        }

    @staticmethod
    def field(p, x, y):
        """Steady double gyre, two counter-rotating cells side by side.

        In a frame rotated by ``rotation`` about the workspace centre, with
        q = (q1, q2) the rotated point: stream function
        psi = (5U/pi) sin(pi (q1 - phase)/5) sin(pi q2/10), V' = (-dpsi/dq2, dpsi/dq1),
        rotated back to the world.  Peak speed |U|; divergence-free.
        """
        c, s = p["cos_rotation"], p["sin_rotation"]
        dx, dy = x - CENTRE, y - CENTRE
        q1 = c * dx + s * dy + CENTRE
        q2 = -s * dx + c * dy + CENTRE
        a = 5.0 * p["speed"] / np.pi
        k1, k2 = np.pi / 5.0, np.pi / 10.0
        s1, c1 = fastmath.sin(k1 * (q1 - p["phase"])), fastmath.cos(k1 * (q1 - p["phase"]))
        s2, c2 = fastmath.sin(k2 * q2), fastmath.cos(k2 * q2)
        u1 = -a * k2 * s1 * c2
        u2 = a * k1 * c1 * s2
        return c * u1 - s * u2, s * u1 + c * u2


class SourceSink(OnePole):
    """Regularized source (U > 0) or sink (U < 0) at (cx, cy):
    V = (U/R) exp((1 - rho^2/R^2)/2) (x - cx, y - cy); radial speed peaks at |U| on rho = R."""

    name, profile = "source_sink", staticmethod(_gauss_radial)


class SourceSinkPair(FlowFamily):
    name = "source_sink_pair"

    def sample(self, rng, cfg):
        c = cfg["source_sink_pair"]
        mx, my = rng.uniform(*c["midpoint"], size=2)
        half = 0.5 * rng.uniform(*c["separation"])
        ex, ey = _unit(rng.uniform(0.0, 2 * np.pi))
        u = rng.uniform(*cfg["speed"])
        p = {
            "speed": u,
            "strength": 1.0,
            "x1": mx - half * ex,
            "y1": my - half * ey,
            "x2": mx + half * ex,
            "y2": my + half * ey,
            "radius": rng.uniform(*c["core_radius"]),
        }
        p["strength"] = u / _peak_speed(self.field, p)
        return p

    @staticmethod
    def field(p, x, y):
        """A source at (x1, y1) and a sink at (x2, y2), each a regularized pole of
        core R: V = g(p - p1) - g(p - p2), g(d) = (S/R) exp((1 - |d|^2/R^2)/2) d, with
        the pole strength S scaled so that the peak speed over the workspace is U.
        Water runs from source to sink."""
        ax, ay = _gauss_radial(x, y, p["x1"], p["y1"], p["strength"], p["radius"])
        bx, by = _gauss_radial(x, y, p["x2"], p["y2"], p["strength"], p["radius"])
        return ax - bx, ay - by


class Gradient(FlowFamily):
    name = "gradient"

    def sample(self, rng, cfg):
        return {
            "speed": rng.uniform(*cfg["speed"]),
            "angle": rng.uniform(0.0, 2 * np.pi),
            "gradient_angle": rng.uniform(0.0, 2 * np.pi),
            "sharpness": rng.uniform(*cfg["gradient"]["sharpness"]),
        }

    @staticmethod
    def field(p, x, y):
        """A current of fixed direction phi whose speed grows across the workspace
        along the direction beta: V = U (1 + tanh(k xi))/2 (cos phi, sin phi),
        xi = ((x, y) - (5, 5)) . (cos beta, sin beta) / 5.  Compressible unless beta is
        perpendicular to phi."""
        c, s = p["cos_angle"], p["sin_angle"]
        gc, gs = p["cos_gradient_angle"], p["sin_gradient_angle"]
        xi = ((x - CENTRE) * gc + (y - CENTRE) * gs) / 5.0
        m = p["speed"] * 0.5 * (1.0 + np.tanh(p["sharpness"] * xi))
        return m * c, m * s


class Shear(FlowFamily):
    name = "shear"

    def sample(self, rng, cfg):
        c = cfg["shear"]
        return {
            "speed": rng.uniform(*cfg["speed"]),
            "angle": rng.uniform(0.0, 2 * np.pi),
            "offset": rng.uniform(*c["offset"]),
            "width": rng.uniform(*c["width"]),
        }

    @staticmethod
    def field(p, x, y):
        """Shear layer: V = U tanh(eta/w) (cos phi, sin phi), eta = ((x, y) - (5, 5)) .
        (-sin phi, cos phi) - offset.  The flow runs along phi and varies only across
        it, so it is the curl of psi = U w log cosh(eta/w): divergence-free."""
        c, s = p["cos_angle"], p["sin_angle"]
        eta = -(x - CENTRE) * s + (y - CENTRE) * c - p["offset"]
        m = p["speed"] * np.tanh(eta / p["width"])
        return m * c, m * s


class TurbulentPatch(FlowFamily):
    name = "turbulent_patch"

    def sample(self, rng, cfg):
        c = cfg["turbulent_patch"]
        k = int(c["eddies"])
        cx, cy = rng.uniform(*c["centre"], size=2)
        r = rng.uniform(*c["patch_radius"]) * np.sqrt(rng.random(k))
        th = rng.uniform(0.0, 2 * np.pi, k)
        u = rng.uniform(*cfg["speed"])
        p = {
            "speed": u,
            "ex": cx + r * np.cos(th),
            "ey": cy + r * np.sin(th),
            "eddy_speed": rng.choice([-1.0, 1.0], k) * rng.uniform(0.5, 1.0, k),
            "eddy_radius": rng.uniform(*c["eddy_core"], size=k),
        }
        p["eddy_speed"] *= u / _peak_speed(self.field, p)
        return p

    @staticmethod
    def field(p, x, y):
        """A localized patch of K small Gaussian eddies of random sign, centres
        scattered within the patch radius: V = sum_k swirl(p; e_k, U_k, R_k), with
        swirl the vortex family's field, relative eddy strengths |U_k| uniform in
        [0.5, 1], scaled so that the peak speed over the workspace is U.
        Divergence-free; vanishes far from the patch."""
        vx, vy = _gauss_swirl(x[..., None], y[..., None], p["ex"], p["ey"], p["eddy_speed"], p["eddy_radius"])
        return vx.sum(-1), vy.sum(-1)


class RandomFourier(FlowFamily):
    name = "random_fourier"

    def sample(self, rng, cfg):
        c = cfg["random_fourier"]
        k = int(c["modes"])
        kmag = 2 * np.pi / rng.uniform(*c["wavelength"], size=k)
        th = rng.uniform(0.0, 2 * np.pi, k)
        w = rng.standard_normal(k)
        w *= np.sqrt(2.0) / np.linalg.norm(w)
        u = rng.uniform(*cfg["speed"])
        p = {
            "speed": u,
            "kx": kmag * np.cos(th),
            "ky": kmag * np.sin(th),
            "amp": w / kmag,
            "phase": rng.uniform(0.0, 2 * np.pi, k),
        }
        p["amp"] *= u / _peak_speed(self.field, p)
        return p

    @staticmethod
    def field(p, x, y):
        """Random Fourier stream function psi = sum_k A_k sin(k_k . p + phi_k);
        V = (dpsi/dy, -dpsi/dx) = sum_k A_k cos(k_k . p + phi_k) (k_y, -k_x).
        Mode amplitudes A_k |k_k| are Gaussian, scaled so that the peak speed over
        the workspace is U.  Divergence-free."""
        arg = x[..., None] * p["kx"] + y[..., None] * p["ky"] + p["phase"]
        a = p["amp"] * fastmath.cos(arg)
        return (a * p["ky"]).sum(-1), (-a * p["kx"]).sum(-1)


FAMILIES: dict[str, FlowFamily] = {
    cls.name: cls()
    for cls in (NoFlow, Uniform, Vortex, DoubleGyre, SourceSink, SourceSinkPair, Gradient, Shear, TurbulentPatch,
                RandomFourier)
}
assert tuple(FAMILIES) == FLOW_FAMILIES


@dataclass(frozen=True)
class Flow:
    """One static flow instance: ``velocity(xy)`` maps (..., 2) points to (..., 2) velocities."""

    family: str
    params: dict = dc_field(default_factory=dict)

    def peak_speed(self) -> float:
        """The instance's peak speed over the workspace (the 41 x 41 grid that normalizes the fields)."""
        return _peak_speed(FAMILIES[self.family].field, prepare(self.params))

    def velocity(self, xy) -> np.ndarray:
        xy = np.asarray(xy, dtype=np.float64)
        if xy.shape[-1:] != (2,):
            raise ValueError(f"flow points must have shape (..., 2), got {xy.shape}")
        x, y = xy[..., 0], xy[..., 1]
        vx, vy = FAMILIES[self.family].field(prepare(self.params), x, y)
        return np.stack(np.broadcast_arrays(vx, vy, x)[:2], axis=-1)

    def param_vector(self) -> np.ndarray:
        """Instance parameters flattened in ``param_names()`` order."""
        if not self.params:
            return np.zeros(0)
        return np.concatenate([np.atleast_1d(np.asarray(v, dtype=np.float64)) for v in self.params.values()])

    def param_names(self) -> list[str]:
        names = []
        for k, v in self.params.items():
            v = np.asarray(v)
            names += [k] if v.ndim == 0 else [f"{k}[{i}]" for i in range(v.size)]
        return names


def make_flow(family: str, rng: np.random.Generator, cfg: dict | None = None) -> Flow:
    """Draw one instance of ``family`` from the ``sim.flows`` config ranges (None: default profile)."""
    if family not in FAMILIES:
        raise ValueError(f"unknown flow family {family!r}; expected one of {FLOW_FAMILIES}")
    if cfg is None:
        from flowmo.config import default_config

        cfg = default_config()["sim"]["flows"]
    params = FAMILIES[family].sample(rng, cfg)
    return Flow(family, {k: np.asarray(v, dtype=np.float64) for k, v in params.items()})


class FlowBatch:
    """Many flow instances, one per vehicle, evaluated family by family.

    ``velocity(xy)`` takes (n, 2) points, the i-th evaluated in the i-th flow;
    each family present is one vectorized call over its instances (at most ten
    calls), never a per-vehicle loop.
    """

    def __init__(self, flows: Sequence[Flow]):
        self.flows = list(flows)
        self.n = len(flows)
        fam = np.array([FLOW_FAMILIES.index(f.family) for f in flows], dtype=np.int64)
        self.groups = []
        for k, name in enumerate(FLOW_FAMILIES):
            idx = np.flatnonzero(fam == k)
            if idx.size == 0 or name == "none":
                continue
            keys = flows[idx[0]].params.keys()
            params = prepare({key: np.stack([flows[i].params[key] for i in idx]) for key in keys})
            sel = slice(int(idx[0]), int(idx[-1]) + 1) if idx[-1] - idx[0] + 1 == idx.size else idx
            self.groups.append((FAMILIES[name].field, sel, params))

    def evaluate(self, x: np.ndarray, y: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """Velocity components (vx, vy), each (n,), at coordinates x, y of shape (n,)."""
        vx, vy = np.zeros(self.n), np.zeros(self.n)
        for fn, sel, params in self.groups:
            vx[sel], vy[sel] = fn(params, x[sel], y[sel])
        return vx, vy

    def velocity(self, xy: np.ndarray) -> np.ndarray:
        """Velocities (n, 2) at points (n, 2), the i-th point in the i-th flow."""
        xy = np.asarray(xy, dtype=np.float64)
        if xy.shape != (self.n, 2):
            raise ValueError(f"expected points of shape ({self.n}, 2), got {xy.shape}")
        return np.stack(self.evaluate(xy[:, 0], xy[:, 1]), axis=-1)
