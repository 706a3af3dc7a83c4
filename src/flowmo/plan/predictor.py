"""A trained world model as the sampling planner's predictor.

The model sees only what it was trained on: the real history of clean
rendered frames and executed actions.  Each new frame is rendered and encoded
once, when it is observed; its embedding is kept in a 32-step history (the
window's ``HISTORY``), so a decision never re-encodes the history.  Start of
an episode: the history is padded with the first frame's embedding and zero
actions, which is exact for a boat that starts at rest with idle thrusters,
as every planning episode does.  Per decision the latent state is computed
once per episode, then every candidate of every episode is rolled out as one
batched tensor under ``torch.no_grad()`` (in slices, after an out-of-memory error: ``flowmo.memory``), by
torch or (``rollout="onnxruntime"``) by the model's own rollout traced onto ONNX Runtime (``flowmo.plan.ort``).
"""

from __future__ import annotations

import numpy as np
import torch

from flowmo.memory import in_chunks
from flowmo.models.base import map_state
from flowmo.render import render
from flowmo.windows import HISTORY


def _rows(state, rows):
    """The model state at ``rows`` (an index array or a slice)."""
    return map_state(lambda s: s[rows], state)


def _repeat(state, n: int):
    """The model state with each row repeated ``n`` times in place (a decision's candidates of one episode)."""
    return map_state(lambda s: s.repeat_interleave(n, dim=0), state)


class ModelPredictor:
    def __init__(self, model, boats, size: int, device="cpu", chunk: int = 0, hull_scale: float = 1.0,
                 rollout: str = "torch"):
        from flowmo.plan.ort import ROLLOUTS, RolloutError

        if rollout not in ROLLOUTS:
            raise RolloutError(f"unknown plan.rollout {rollout!r}; expected one of {ROLLOUTS}")
        if rollout == "onnxruntime" and torch.device(device).type != "cpu":
            raise RolloutError(f"plan.rollout: onnxruntime runs on the CPU, but plan.device resolved to {device}; "
                               f"set plan.rollout: torch to plan on the GPU")
        self.rollout = rollout
        self._traced = {}  # horizon: the model's rollout traced onto ONNX Runtime (rollout="onnxruntime")
        self.model = model.eval()
        self.chunk = int(chunk)  # candidate rollouts at a time (0: all; fewer after an out-of-memory error)
        self.boats = list(boats)
        self.size = int(size)
        self.hull_scale = float(hull_scale)  # the hull's drawn scale in the frames the model was trained on
        self.device = torch.device(device)
        self.dtype = next(model.parameters()).dtype  # actions in the model's own precision (float32 as trained)
        self.cols = torch.as_tensor(np.asarray(model.offsets) + HISTORY - 1, device=self.device)
        self.emb = None  # (E, HISTORY, embed)
        self.actions = torch.zeros((len(self.boats), HISTORY, 3), dtype=self.dtype, device=self.device)
        self._state = None

    def observe(self, state: np.ndarray, action: np.ndarray | None = None) -> None:
        """The simulator's new true state (n, 9) (rendered, never read otherwise) and the action that led to it."""
        poses = state[:, :3]
        if self.device.type != "cpu":
            frames = render(torch.as_tensor(poses, device=self.device), self.boats, self.size, self.hull_scale)
        else:
            frames = torch.from_numpy(render(poses, self.boats, self.size, self.hull_scale))
        with torch.no_grad():
            e = self.model.encoder(frames)
        if self.emb is None:
            self.emb = e[:, None].repeat(1, HISTORY, 1)
        else:
            self.emb = torch.cat([self.emb[:, 1:], e[:, None]], dim=1)
            a = torch.as_tensor(action, dtype=self.dtype, device=self.device)
            self.actions = torch.cat([self.actions[:, 1:], a[:, None]], dim=1)
        self._state = None

    def __call__(self, cand: np.ndarray, rows=None) -> np.ndarray:
        """Predicted poses (E, N, Hp + 1, 4) of candidates (E, N, Hp, 3); ``rows``, if given, names the E
        episodes (of those observed) the candidates are for."""
        E, N, Hp, _ = cand.shape
        with torch.no_grad():
            if self._state is None:
                self._state = self.model.encode_embeddings(self.emb[:, self.cols], self.actions)
            fut = torch.as_tensor(cand.reshape(E * N, Hp, 3), dtype=self.dtype, device=self.device)
            state = self._state if rows is None else _rows(self._state, torch.as_tensor(rows, device=self.device))
            state = _repeat(state, N)

            def part(sl):
                sub = _rows(state, sl)
                if self.rollout == "torch":
                    return self.model.rollout(sub, fut[sl])[0].double().cpu().numpy()
                if Hp not in self._traced:
                    from flowmo.plan.ort import OrtRollout

                    self._traced[Hp] = OrtRollout(self.model, sub, fut[sl], torch.get_num_threads())
                return self._traced[Hp](sub, fut[sl]).astype(np.float64)

            parts, fitted = in_chunks(part, E * N, self.chunk or E * N, "planning (candidate rollouts)",
                                      "plan.planner.candidates or plan.episodes")
            if fitted < (self.chunk or E * N):
                self.chunk = fitted  # the next decision starts from the size that fitted
            poses = np.concatenate(parts)
        return poses.reshape(E, N, Hp + 1, 4)
