"""Overlay drawer for paper figures only: flow arrows, goals and trails on top of a frame.

Nothing here ever feeds a model: the model's observations are the clean frames of
``flowmo.render``.  Every helper draws on a matplotlib Axes whose data
coordinates are the world [0, 10] x [0, 10] metres (x right, y up), the same
frame as the poses; ``show_frame`` places a rendered frame there (row 0 at the
top is y = 10, see ``flowmo.render``).
"""

from __future__ import annotations

import numpy as np
from matplotlib.patches import Circle

from flowmo.sim import WORKSPACE

#: Default styles (any keyword argument overrides them).
FLOW_STYLE = {"color": "white", "alpha": 0.7, "pivot": "mid", "angles": "xy", "zorder": 2}
GOAL_STYLE = {"color": "gold", "linewidth": 1.5, "zorder": 3}
TRAIL_STYLE = {"color": "orange", "linewidth": 1.2, "zorder": 3}


def _numpy(a) -> np.ndarray:
    """An array-like or a (any-device) torch tensor as a numpy array."""
    if hasattr(a, "detach"):
        a = a.detach().cpu().numpy()
    return np.asarray(a)


def show_frame(ax, frame, **kw):
    """``imshow`` one rendered (S, S, 3) frame over the world square; returns the AxesImage."""
    img = _numpy(frame)
    if img.ndim != 3 or img.shape[-1] != 3:
        raise ValueError(f"frame must have shape (S, S, 3), got {img.shape}")
    opts = {"interpolation": "nearest", "zorder": 0}
    opts.update(kw)
    # origin="upper": row 0 at the top, i.e. at y = WORKSPACE, as the renderer draws it.
    im = ax.imshow(img, extent=(0.0, WORKSPACE, 0.0, WORKSPACE), origin="upper", **opts)
    ax.set_xlim(0.0, WORKSPACE)
    ax.set_ylim(0.0, WORKSPACE)
    ax.set_aspect("equal")
    return im


def draw_flow(ax, flow, n: int = 15, **kw):
    """Quiver of ``flow.velocity(xy)`` at the centres of an n x n grid of cells; returns the Quiver."""
    if n < 1:
        raise ValueError(f"n must be >= 1, got {n}")
    c = (np.arange(n) + 0.5) * (WORKSPACE / n)
    gx, gy = np.meshgrid(c, c)
    xy = np.stack([gx, gy], axis=-1).reshape(-1, 2)
    vel = _numpy(flow.velocity(xy)).reshape(n, n, 2)
    opts = dict(FLOW_STYLE)
    opts.update(kw)
    return ax.quiver(gx, gy, vel[..., 0], vel[..., 1], **opts)


def draw_goals(ax, goals, radius: float = 0.65, **kw):
    """Mark each goal (G, 2) (or one (2,)) with a cross and a circle of the success ``radius``.

    Returns the list of artists (the markers' Line2D, then one Circle per goal).
    """
    g = _numpy(goals).astype(np.float64).reshape(-1, 2)
    opts = dict(GOAL_STYLE)
    opts.update(kw)
    color = opts.pop("color")
    lw = opts.pop("linewidth")
    (marks,) = ax.plot(g[:, 0], g[:, 1], linestyle="none", marker="x", color=color, markeredgewidth=lw, **opts)
    artists = [marks]
    for x, y in g:
        circle = Circle((x, y), radius, fill=False, edgecolor=color, linewidth=lw, linestyle="--", **opts)
        ax.add_patch(circle)
        artists.append(circle)
    return artists


def draw_trail(ax, poses, **kw):
    """Trajectory line through ``poses[:, :2]`` (poses (T, 2 or more)); returns the Line2D."""
    p = _numpy(poses)
    if p.ndim != 2 or p.shape[1] < 2:
        raise ValueError(f"poses must have shape (T, >=2), got {p.shape}")
    opts = dict(TRAIL_STYLE)
    opts.update(kw)
    (line,) = ax.plot(p[:, 0], p[:, 1], **opts)
    return line


__all__ = ["draw_flow", "draw_goals", "draw_trail", "show_frame"]
