"""PlaNet/RSSM-style comparison model: recurrent deterministic state plus a stochastic latent.

Filtering over the 32-frame history: h_k = GRUCell([s_{k-1}, a_{k-1}], h_{k-1}),
prior p(s_k | h_k) and posterior q(s_k | h_k, e_k), both diagonal Gaussians
(std = softplus + 0.1); s_k is drawn from the posterior (its mean in eval
mode).  The open-loop rollout continues with the prior (its mean in eval
mode).  The shared pose head reads [h, s].  Auxiliary loss: the KL divergence
KL(q || p) per history step, summed over the stochastic dimensions and
clamped below at ``free_nats`` (PlaNet/Dreamer free bits), averaged over
steps and batch; training weighs it by ``kl_weight``.
"""

from __future__ import annotations

import torch
from torch import nn
from torch.nn import functional as fn

from flowmo.models.base import WorldModel
from flowmo.models.layers import Encoder, PoseHead, mlp
from flowmo.names import HISTORY

#: Every frame of the history, o_{t-31..t}: the filter runs over all of them.
OFFSETS = tuple(range(1 - HISTORY, 1))
MIN_STD = 0.1


def _gaussian(params):
    mean, raw = params.chunk(2, dim=-1)
    return mean, fn.softplus(raw) + MIN_STD


def gaussian_kl(qm, qs, pm, ps):
    """KL(q || p) of diagonal Gaussians q = N(qm, qs^2), p = N(pm, ps^2), summed over the last dimension."""
    return (torch.log(ps / qs) + (qs ** 2 + (qm - pm) ** 2) / (2 * ps ** 2) - 0.5).sum(-1)


def free_bits(kl, free_nats: float):
    """The KL loss term: each step's KL clamped below at ``free_nats``, averaged (no gradient below it)."""
    return torch.clamp(kl, min=free_nats).mean()


class RSSM(WorldModel):
    offsets = OFFSETS

    def __init__(self, cfg: dict):
        super().__init__()
        self.encoder = Encoder(tuple(cfg["channels"]), cfg["embed"])
        d, s, w = cfg["deter"], cfg["stoch"], cfg["hidden"]
        self.cell = nn.GRUCell(s + 3, d)
        self.prior_net = mlp([d, w, 2 * s])
        self.post_net = mlp([d + cfg["embed"], w, 2 * s])
        self.head = PoseHead(d + s, cfg["head_hidden"])
        self.deter, self.stoch = d, s
        self.free_nats = float(cfg["free_nats"])
        self._noise = None  # the training step's draws while ``forward`` runs (``training_noise``)

    def training_noise(self, batch: int, horizon: int):
        """Standard normal draws (batch, 32 + horizon, stoch): one per history and rollout step, in the order
        (step, window, dimension) in which per-step ``randn`` calls of (batch, stoch) draw them (the same
        numbers when batch x stoch is a multiple of 16, as it is for every profile)."""
        p = next(self.parameters())
        return torch.randn(len(OFFSETS) + horizon, batch, self.stoch, device=p.device, dtype=p.dtype).transpose(0, 1)

    def forward(self, frames, index, hist_actions, fut_actions, context="inferred", perm=None, noise=None):
        self._noise = noise
        try:
            return super().forward(frames, index, hist_actions, fut_actions, context, perm)
        finally:
            self._noise = None

    def _sample(self, mean, std, k: int):
        """A draw of step ``k`` (history steps first, then the rollout's): from ``forward``'s noise if given,
        else fresh; the mean in eval mode."""
        if not self.training:
            return mean
        return mean + std * (self._noise[:, k] if self._noise is not None else torch.randn_like(std))

    def encode_embeddings(self, emb, hist_actions):
        """Filtering over the history: (h, s) at time t and the per-step KL (B, 32).

        Only the posterior feeds the recursion, so the prior of every history step is computed after the
        loop, over the 32 stacked h at once, and so is the KL; the posterior's first layer is one product
        over the embeddings of all steps (their share of it) plus one over h per step."""
        B, K = emb.shape[:2]
        h = emb.new_zeros(B, self.deter)
        s = emb.new_zeros(B, self.stoch)
        first = self.post_net[0]
        e_part = fn.linear(emb, first.weight[:, self.deter:], first.bias)  # (B, K, hidden)
        hs, posts = [], []
        for k in range(K):
            h = self.cell(torch.cat([s, hist_actions[:, k]], dim=-1), h)
            x = fn.silu(fn.linear(h, first.weight[:, :self.deter]) + e_part[:, k])
            qm, qs = _gaussian(self.post_net[2](x))
            s = self._sample(qm, qs, k)
            hs.append(h)
            posts.append((qm, qs))
        pm, ps = _gaussian(self.prior_net(torch.stack(hs, dim=1)))
        qm, qs = (torch.stack(q, dim=1) for q in zip(*posts))
        return h, s, gaussian_kl(qm, qs, pm, ps)  # kl: (B, 32)

    def probe_features(self, state) -> dict[str, torch.Tensor]:
        """The deterministic and stochastic state [h_t, s_t] (the posterior mean in evaluation)."""
        h, s, _ = state
        return {"latent": torch.cat([h, s], dim=1)}

    def rollout(self, state, fut_actions, context="inferred", perm=None):
        self._no_context(context)
        h, s, kl = state
        latents = [torch.cat([h, s], dim=-1)]
        for t in range(fut_actions.shape[1]):
            h = self.cell(torch.cat([s, fut_actions[:, t]], dim=-1), h)
            s = self._sample(*_gaussian(self.prior_net(h)), len(OFFSETS) + t)
            latents.append(torch.cat([h, s], dim=-1))
        poses = self.head(torch.stack(latents, dim=1))  # the head once, over the H + 1 stacked latents
        aux = {"kl": free_bits(kl, self.free_nats), "kl_raw": kl.mean().detach()}
        return poses, aux
