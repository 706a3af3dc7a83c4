"""LeWorldModel-style comparison model: current-frame latent and an action-conditioned MLP predictor.

The current frame alone is encoded (``layers.Encoder``) and projected to a
latent z_t; an MLP predictor rolls it forward residually,
z_{h+1} = z_h + P(z_h, a_h); the shared pose head reads every z.  No
history, no context.
"""

from __future__ import annotations

import torch
from torch import nn

from flowmo.models.base import WorldModel
from flowmo.models.layers import Encoder, PoseHead, mlp


class LeWM(WorldModel):
    offsets = (0,)

    def __init__(self, cfg: dict):
        super().__init__()
        self.encoder = Encoder(tuple(cfg["channels"]), cfg["embed"])
        d, w = cfg["latent"], cfg["predictor_hidden"]
        self.proj = nn.Linear(cfg["embed"], d)
        self.P = mlp([d + 3] + [w] * cfg["predictor_layers"] + [d])
        self.head = PoseHead(d, cfg["head_hidden"])

    def encode_embeddings(self, emb, hist_actions):
        return self.proj(emb[:, 0])

    def rollout(self, state, fut_actions, context="inferred", perm=None):
        self._no_context(context)
        z = state
        latents = [z]
        for h in range(fut_actions.shape[1]):
            z = z + self.P(torch.cat([z, fut_actions[:, h]], dim=-1))
            latents.append(z)
        return self.head(torch.stack(latents, dim=1)), {}  # the head once, over the H + 1 stacked latents
