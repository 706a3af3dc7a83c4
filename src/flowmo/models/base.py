"""The supervised pose-rollout interface every world model implements.

A model declares the history ``offsets`` (frame offsets relative to the
window's time t, all <= 0) whose frames it reads.  The batch assembler
renders and passes each distinct frame once (``frames``, (U, S, S, 3) uint8)
with an ``index`` (B, K) into them for the K offsets; the model encodes the U
frames once and gathers.  ``hist_actions`` (B, 32, 3) are a_{t-32..t-1} (the
action that led into each history frame) and ``fut_actions`` (B, H, 3) are
a_t..a_{t+H-1}.  ``forward`` returns the normalized poses (B, H+1, 4) for
h = 0..H (h = 0 is the current-pose reconstruction) and a dict of auxiliary
loss terms.
"""

from __future__ import annotations

import torch
from torch import nn

from flowmo.names import CONTEXTS


def state_parts(state) -> tuple:
    """A model state's tensors in order: a model's latent state is one tensor (B, ...) or a tuple of them
    (FlowMo-WM's ``(z, c)``, PlaNet/RSSM's deterministic and stochastic parts), each with the batch first."""
    return state if isinstance(state, tuple) else (state,)


def map_state(fn, state):
    """``fn`` applied to each tensor of a model state, in the state's own shape (a tensor, or a tuple)."""
    return tuple(fn(s) for s in state) if isinstance(state, tuple) else fn(state)


class WorldModel(nn.Module):
    offsets: tuple[int, ...] = (0,)

    def encode(self, frames, index, hist_actions):
        """Latent state at time t from the history: each distinct frame encoded once, then gathered."""
        return self.encode_embeddings(self.encoder(frames)[index], hist_actions)

    def encode_embeddings(self, emb, hist_actions):
        """Latent state from the (B, K, E) embeddings of the frames at ``offsets`` and the history actions.

        The planner calls this with embeddings it keeps across steps, so no frame is encoded twice.
        """
        raise NotImplementedError

    def rollout(self, state, fut_actions, context: str = "inferred", perm=None):
        """Poses (B, H+1, 4) and auxiliary terms from the latent state under future actions."""
        raise NotImplementedError

    def forward(self, frames, index, hist_actions, fut_actions, context: str = "inferred", perm=None, noise=None):
        """``noise``: the windows' rows of ``training_noise`` (models that sample in training read it)."""
        return self.rollout(self.encode(frames, index, hist_actions), fut_actions, context, perm)

    def training_noise(self, batch: int, horizon: int):
        """The random draws a training step of ``batch`` windows makes, drawn at once as (batch, ...), or None
        for a deterministic model. Drawn for the whole batch, a micro-batch takes its windows' rows, so a step
        split into micro-batches uses the generator exactly as the whole batch does."""
        return None

    def probe_features(self, state) -> dict[str, torch.Tensor]:
        """Named (B, D) feature matrices of the latent state at t for the frozen linear probes
        (``flowmo.probes``): the whole latent state, unless a model names its parts."""
        return {"latent": state}

    def _no_context(self, context):
        if context != "inferred":
            raise ValueError(f"{type(self).__name__} has no context pathway; context={context!r} needs flowmo")

    def offset_columns(self, offsets) -> list[int]:
        """Columns of ``self.offsets`` holding the given offsets."""
        return [self.offsets.index(o) for o in offsets]


def n_params(model: nn.Module) -> int:
    return sum(p.numel() for p in model.parameters())


def check_context(context, perm, batch):
    if context not in CONTEXTS:
        raise ValueError(f"context must be one of {CONTEXTS}, got {context!r}")
    if context == "shuffled":
        if perm is None:
            perm = torch.roll(torch.arange(batch), 1)
        perm = torch.as_tensor(perm)
        if perm.shape != (batch,):
            raise ValueError(f"shuffled context needs a permutation of {batch} windows")
    return perm
