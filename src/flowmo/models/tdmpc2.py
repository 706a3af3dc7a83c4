"""TD-MPC2-style comparison model: compact SimNorm latent from a short history, MLP dynamics.

The last K = 8 frames' embeddings and the actions that led into them are
concatenated and mapped by an MLP to a latent z_t normalized with SimNorm
(softmax over groups of 8), as TD-MPC2's encoder; the dynamics MLP predicts
the next latent, again SimNorm-normalized, z_{h+1} = SimNorm(D(z_h, a_h)),
as TD-MPC2's latent dynamics; the shared pose head reads every z.  No
separate long-context branch.  Both MLPs are built as TD-MPC2 builds its own
(``mlp(..., norm=True)``: LayerNorm and Mish in the hidden layers, LayerNorm
before each SimNorm).
"""

from __future__ import annotations

from functools import partial

import torch
from torch import nn

from flowmo.models.base import WorldModel
from flowmo.models.layers import Encoder, PoseHead, SimNorm, mlp

#: The last eight frames of the history, o_{t-7..t}, fused into the latent.
OFFSETS = tuple(range(-7, 1))


class TDMPC2(WorldModel):
    offsets = OFFSETS

    def __init__(self, cfg: dict):
        super().__init__()
        self.encoder = Encoder(tuple(cfg["channels"]), cfg["embed"])
        d, w = cfg["latent"], cfg["hidden"]
        k = len(OFFSETS)
        simnorm = partial(SimNorm, cfg["simnorm_group"])
        self.fuse = mlp([k * (cfg["embed"] + 3), w, d], act=nn.Mish, out_act=simnorm, norm=True)
        self.dynamics = mlp([d + 3, w, w, d], act=nn.Mish, out_act=simnorm, norm=True)
        self.head = PoseHead(d, cfg["head_hidden"])

    def encode_embeddings(self, emb, hist_actions):
        x = torch.cat([emb, hist_actions[:, -len(OFFSETS):]], dim=-1).flatten(1)
        return self.fuse(x)

    def rollout(self, state, fut_actions, context="inferred", perm=None):
        self._no_context(context)
        z = state
        latents = [z]
        for h in range(fut_actions.shape[1]):
            z = self.dynamics(torch.cat([z, fut_actions[:, h]], dim=-1))
            latents.append(z)
        return self.head(torch.stack(latents, dim=1)), {}  # the head once, over the H + 1 stacked latents
