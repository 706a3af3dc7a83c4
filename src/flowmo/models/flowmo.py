"""FlowMo-WM (paper: "FlowMo-WM Architecture", Eq. 1).

* Shared CoordConv encoder of each frame (``layers.Encoder``).
* Short branch: a GRU over the last K_z = 8 embeddings with the action that
  led into each frame gives the object-motion state z_t in R^112.
* Long branch: a separate GRU over the 32-step history at stride 4 (frames
  t-28, t-24, ..., t, each with the 4 actions since the previous strided
  frame, concatenated) and a linear read-out give the context c_t in R^8.
* Transition: z_{t+1} = z_t + F(z_t, a_t) + R(z_t, a_t, c_t) - R(z_t, a_t, 0):
  ``base`` is F, ``drift`` is R, and the drift residual is exactly zero when
  c = 0 (both R calls then see identical inputs).
* A pose head maps z to (x, y, cos, sin); the transition is rolled out for H
  steps with c_t held fixed.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as fn

from flowmo.models.base import WorldModel, check_context
from flowmo.models.layers import Encoder, PoseHead, mlp

SHORT = tuple(range(-7, 1))  # K_z = 8 most recent frames
LONG = tuple(range(-28, 1, 4))  # 32-step history at stride 4
STRIDE = 4


class FlowMoWM(WorldModel):
    offsets = tuple(sorted(set(SHORT) | set(LONG)))

    def __init__(self, cfg: dict):
        super().__init__()
        self.encoder = Encoder(tuple(cfg["channels"]), cfg["embed"])
        e, z, c = cfg["embed"], cfg["z_dim"], cfg["c_dim"]
        self.short_gru = nn.GRU(e + 3, z, batch_first=True)
        self.long_gru = nn.GRU(e + 3 * STRIDE, cfg["long_hidden"], batch_first=True)
        self.context_head = nn.Linear(cfg["long_hidden"], c)
        w = cfg["transition_hidden"]
        self.F = mlp([z + 3, w, w, z])
        self.R = mlp([z + 3 + c, cfg["drift_hidden"], cfg["drift_hidden"], z])
        self.head = PoseHead(z, cfg["head_hidden"])
        self.c_dim = c
        self._short = self.offset_columns(SHORT)
        self._long = self.offset_columns(LONG)

    def encode_embeddings(self, emb, hist_actions):
        """(z_t, c_t) from the history's embeddings (B, K, E) and actions."""
        short_in = torch.cat([emb[:, self._short], hist_actions[:, -len(SHORT):]], dim=-1)
        _, z = self.short_gru(short_in)
        B = hist_actions.shape[0]
        n = len(LONG)
        # frame at offset o = -28 + 4j gets a_{t+o-4 .. t+o-1} = hist_actions[:, o+28 : o+32]
        stride_actions = hist_actions[:, -STRIDE * n:].reshape(B, n, STRIDE * 3)
        _, h = self.long_gru(torch.cat([emb[:, self._long], stride_actions], dim=-1))
        return z[0], self.context_head(h[0])

    def probe_features(self, state) -> dict[str, torch.Tensor]:
        """The object-motion state z_t, the context c_t, and both."""
        z, c = state
        return {"z": z, "c": c, "z+c": torch.cat([z, c], dim=1)}

    def base(self, z, a):
        """F(z, a): action-conditioned base dynamics."""
        return self.F(torch.cat([z, a], dim=-1))

    def drift(self, z, a, c):
        """R(z, a, c): context-dependent drift."""
        return self.R(torch.cat([z, a, c], dim=-1))

    def transition(self, z, a, c):
        """z + F(z, a) + R(z, a, c) - R(z, a, 0), as the paper writes it (``rollout`` computes the same)."""
        return z + self.base(z, a) + (self.drift(z, a, c) - self.drift(z, a, torch.zeros_like(c)))

    def drift_residual(self, z, a, cw):
        """R(z, a, c) - R(z, a, 0) given ``cw``, the context's share of R's first layer (W_c c, ``rollout``).

        The same function as in ``transition``, in fewer operations: both calls share the first layer's
        product over (z, a) (only W_c c differs), run their second layer as one product over the two
        stacked, and their last layer once, on the difference of its inputs. Its bias enters as b - b: it
        cancels, and its gradient is 0, not absent, so AdamW still decays it, as with two calls. With c = 0,
        ``cw`` is exactly 0, the two halves are identical and the residual is exactly 0."""
        first, mid, last = self.R[0], self.R[2], self.R[4]
        n = z.shape[0]
        za = fn.linear(torch.cat([z, a], dim=-1), first.weight[:, :-self.c_dim], first.bias)
        x = fn.silu(torch.cat([za + cw, za]))
        x = fn.silu(mid(x))
        return fn.linear(x[:n] - x[n:], last.weight, last.bias - last.bias)  # b - b: its gradient stays 0

    def rollout(self, state, fut_actions, context="inferred", perm=None):
        """Poses for h = 0..H: the transition rolled out with c held fixed, the pose head applied once to
        the H + 1 stacked latents."""
        z, c = state
        perm = check_context(context, perm, z.shape[0])
        if context == "zero":
            c = torch.zeros_like(c)
        elif context == "shuffled":
            c = c[perm.to(c.device)]
        cw = fn.linear(c, self.R[0].weight[:, -self.c_dim:])
        latents = [z]
        for h in range(fut_actions.shape[1]):
            a = fut_actions[:, h]
            z = z + self.base(z, a) + self.drift_residual(z, a, cw)
            latents.append(z)
        return self.head(torch.stack(latents, dim=1)), {}
