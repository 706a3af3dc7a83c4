"""Windows: the training and evaluation samples (paper: "Training and Evaluation").

Index convention (states s_0..s_T and actions a_0..a_{T-1} of an episode,
a_k taking s_k to s_{k+1}; frame o_k is rendered from s_k):

* a window at time t reads the frames o_{t-31..t} (``HISTORY`` = 32), the 32
  history actions a_{t-32..t-1} (a_{k-1} is the action that led into o_k),
  the future actions a_t..a_{t+H-1}, and the targets y_t..y_{t+H}: the
  current pose y_t and the H future poses;
* valid t: 32 <= t <= T - H, so T = 300 and H = 60 give 209 windows per
  episode (501,600 over 2,400 episodes, as in the paper);
* y = (x / 10, y / 10, cos psi, sin psi).

A model reads only the frames at its ``offsets`` (relative to t); a batch
renders each distinct (episode, frame) once.
"""

from __future__ import annotations

import numpy as np
import torch

from flowmo.names import HISTORY
from flowmo.render import hull_scale_for, render
from flowmo.seeding import rng_for
from flowmo.sim import pose_targets  # noqa: F401  (the windows' targets; imported from here too)


def valid_times(steps: int, horizon: int) -> np.ndarray:
    """Window times t of one episode with ``steps`` transitions."""
    return np.arange(HISTORY, steps - horizon + 1)


def window_index(n_episodes: int, steps: int, horizon: int) -> np.ndarray:
    """(N, 2) int64 (episode, t) of every valid window, episode-major."""
    t = valid_times(steps, horizon)
    if t.size == 0:
        raise ValueError(f"episodes of {steps} steps hold no window of history {HISTORY} and horizon {horizon}")
    ep = np.repeat(np.arange(n_episodes), t.size)
    return np.stack([ep, np.tile(t, n_episodes)], axis=1).astype(np.int64)


def draw_pool(windows: np.ndarray, size: int, seed: int, name: str) -> np.ndarray:
    """A fixed pool of ``size`` windows drawn without replacement (seeded by ``name``)."""
    if size > len(windows):
        raise ValueError(f"pool of {size} windows asked for, but only {len(windows)} valid windows exist")
    pick = rng_for(seed, "pool", name).permutation(len(windows))[:size]
    return windows[pick]


class WindowBatcher:
    """Assembles batches of windows from a dataset: frames rendered once per batch, actions, targets.

    On the CPU with numpy gathers; on a CUDA device (or with ``gather_on_device``) with torch on the
    device, from a copy of the split's states and actions there: the same tensors, no host round trip.
    The frames are ``size`` px with the hull drawn ``hull_scale`` times its size (``render.hull_scale_for``).
    """

    def __init__(self, dataset, horizon: int, size: int, device="cpu", gather_on_device: bool | None = None,
                 hull_scale: float = 1.0):
        self.states = dataset["states"]
        self.actions = dataset["actions"]
        self.boat = dataset["boat"].astype(np.int64)
        self.steps = dataset.steps
        self.horizon = int(horizon)
        self.size = int(size)
        self.hull_scale = float(hull_scale)
        self.device = torch.device(device)
        if valid_times(self.steps, self.horizon).size == 0:
            raise ValueError(f"dataset episodes of {self.steps} steps are too short for horizon {horizon}")
        self.on_device = None
        if gather_on_device is None:
            gather_on_device = self.device.type != "cpu"
        if gather_on_device:  # the split's states and actions live on the device (tens of MB at most)
            self.on_device = {k: torch.as_tensor(np.ascontiguousarray(v), device=self.device)
                              for k, v in (("states", self.states), ("actions", self.actions), ("boat", self.boat))}

    @classmethod
    def for_config(cls, dataset, cfg: dict, device="cpu", **kw) -> WindowBatcher:
        """The batcher of a config's windows and frames: ``windows.horizon``, ``render.size`` and the hull's
        drawn scale (``render.hull_scale``)."""
        return cls(dataset, cfg["windows"]["horizon"], cfg["render"]["size"], device,
                   hull_scale=hull_scale_for(cfg["render"]), **kw)

    def batch(self, windows: np.ndarray, offsets) -> dict:
        """Tensors for (B, 2) (episode, t) windows and a model's frame ``offsets``."""
        if self.on_device is not None:
            return self._batch_on_device(windows, offsets)
        ep, t = windows[:, 0], windows[:, 1]
        offsets = np.asarray(offsets, dtype=np.int64)
        frame_t = t[:, None] + offsets[None, :]  # (B, K)
        key = ep[:, None] * (self.steps + 1) + frame_t
        uniq, inverse = np.unique(key, return_inverse=True)
        u_ep, u_t = uniq // (self.steps + 1), uniq % (self.steps + 1)
        poses = self.states[u_ep, u_t, :3]
        frames = torch.from_numpy(render(poses, self.boat[u_ep], self.size, self.hull_scale)).to(self.device)
        hist = self.actions[ep[:, None], t[:, None] + np.arange(-HISTORY, 0)[None, :]]
        fut = self.actions[ep[:, None], t[:, None] + np.arange(self.horizon)[None, :]]
        target = pose_targets(self.states[ep[:, None], t[:, None] + np.arange(self.horizon + 1)[None, :]])
        as_t = lambda a: torch.as_tensor(np.ascontiguousarray(a), dtype=torch.float32, device=self.device)
        return {
            "frames": frames,
            "index": torch.as_tensor(inverse.reshape(key.shape), device=self.device),
            "hist_actions": as_t(hist),
            "fut_actions": as_t(fut),
            "target": as_t(target),
        }

    def _batch_on_device(self, windows: np.ndarray, offsets) -> dict:
        """``batch`` on a CUDA device: the same gathers as torch indexing of the device-resident split, the
        frames rendered there; only the (B, 2) window list crosses from the host."""
        d = self.on_device
        w = torch.as_tensor(windows, dtype=torch.int64, device=self.device)
        ep, t = w[:, 0], w[:, 1]
        offsets = torch.as_tensor(np.asarray(offsets, dtype=np.int64), device=self.device)
        key = ep[:, None] * (self.steps + 1) + t[:, None] + offsets[None, :]
        uniq, inverse = torch.unique(key, return_inverse=True)
        u_ep, u_t = uniq // (self.steps + 1), uniq % (self.steps + 1)
        frames = render(d["states"][u_ep, u_t, :3], d["boat"][u_ep], self.size, self.hull_scale)
        hist_t = t[:, None] + torch.arange(-HISTORY, 0, device=self.device)[None, :]
        fut_t = t[:, None] + torch.arange(self.horizon, device=self.device)[None, :]
        tgt_t = t[:, None] + torch.arange(self.horizon + 1, device=self.device)[None, :]
        target = pose_targets(d["states"][ep[:, None], tgt_t])
        return {
            "frames": frames,
            "index": inverse.reshape(key.shape),
            "hist_actions": d["actions"][ep[:, None], hist_t].float(),
            "fut_actions": d["actions"][ep[:, None], fut_t].float(),
            "target": target.float(),
        }
