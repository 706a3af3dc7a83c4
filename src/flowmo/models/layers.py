"""Layers shared by the four world models: the CoordConv image encoder, the pose head, MLPs, SimNorm.

Paper: "FlowMo-WM Architecture".  Every model uses the same encoder family
(``Encoder``: RGB plus normalized x and y coordinate maps, four stride-2
convolutions with SiLU, adaptive average pooling, a linear projection and
LayerNorm) and the same pose head (``PoseHead``: an MLP from a latent to the
normalized pose (x, y, cos psi, sin psi)).
"""

from __future__ import annotations

import torch
from torch import nn


def mlp(sizes, act=nn.SiLU, out_act=None, norm=False) -> nn.Sequential:
    """Linear layers of the given sizes with ``act`` between them (and ``out_act`` after the last, if any).

    ``norm``: a LayerNorm after every Linear that an activation follows, as TD-MPC2 builds its MLPs (its
    ``NormedLinear``; with ``act=nn.Mish`` and ``out_act`` SimNorm, the softmax sees logits of unit scale)."""
    layers = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        after = act if i < len(sizes) - 2 else out_act
        if after is not None:
            layers += [nn.LayerNorm(sizes[i + 1]), after()] if norm else [after()]
    return nn.Sequential(*layers)


# Without gradients the encoder runs over at most this many bytes' worth of frames at a time, reckoned at
# 64 bytes per pixel (about what the float input and the first convolution's output hold per pixel): 1,024
# frames at 160 px, 25,600 at 32 px (so the default and test profiles' chunks never split). An evaluation
# chunk of 256 PlaNet/RSSM windows (8,192 frames) at 160 px peaked at 22.1 GB without it (PROTOCOL 19).
INFERENCE_BYTES = 64 * 160 * 160 * 1024


class Encoder(nn.Module):
    """CoordConv encoder: (U, S, S, 3) uint8 frames -> (U, embed) embeddings.

    Input channels: RGB / 255 and the pixel centres' normalized world
    coordinates x / 10 and y / 10 (the same normalization as the pose
    targets; row 0 is y = 10, see ``flowmo.render``).  Four 3x3 stride-2
    convolutions, each followed by a per-frame, per-channel normalization over
    the image (GroupNorm with one group per channel) and SiLU; adaptive
    average pooling to ``pool`` x ``pool``, a linear projection to ``embed``
    and LayerNorm.  The normalization removes each channel's image-wide
    pattern (water and coordinate ramps), so the few pixels of the boat carry
    the signal from the first step (paper/PROTOCOL.md, section 9).  A frame's
    embedding depends on that frame alone (so inference may take the frames
    in slices, ``INFERENCE_BYTES``).  The parameter count does not depend on
    the image size.
    """

    def __init__(self, channels=(32, 64, 64, 128), embed: int = 128, pool: int = 2):
        super().__init__()
        convs, c_in = [], 5
        for c in channels:
            convs += [nn.Conv2d(c_in, c, 3, stride=2, padding=1), nn.GroupNorm(c, c), nn.SiLU()]
            c_in = c
        self.conv = nn.Sequential(*convs)
        self.pool = nn.AdaptiveAvgPool2d(pool)
        self.proj = nn.Linear(c_in * pool * pool, embed)
        self.norm = nn.LayerNorm(embed)
        self.embed = embed
        self._coords = {}

    def coords(self, size: int, device, dtype) -> torch.Tensor:
        key = (size, str(device), dtype)
        if key not in self._coords:
            centre = (torch.arange(size, device=device, dtype=dtype) + 0.5) / size
            ys, xs = torch.meshgrid(1.0 - centre, centre, indexing="ij")
            self._coords[key] = torch.stack([xs, ys])[None]  # (1, 2, S, S)
        return self._coords[key]

    def forward(self, frames: torch.Tensor) -> torch.Tensor:
        if frames.ndim != 4 or frames.shape[-1] != 3 or frames.dtype != torch.uint8:
            raise ValueError(f"frames must be (U, S, S, 3) uint8, got {tuple(frames.shape)} {frames.dtype}")
        if not torch.is_grad_enabled():  # inference: frames at a time whose activations stay under a bound
            per = max(1, INFERENCE_BYTES // (64 * frames.shape[1] * frames.shape[2]))
            if frames.shape[0] > per:
                return torch.cat([self._embed(frames[i:i + per]) for i in range(0, frames.shape[0], per)])
        return self._embed(frames)

    def _embed(self, frames: torch.Tensor) -> torch.Tensor:
        dtype = self.proj.weight.dtype
        x = frames.permute(0, 3, 1, 2).to(dtype) / 255.0
        c = self.coords(frames.shape[1], frames.device, dtype).expand(frames.shape[0], -1, -1, -1)
        x = self.conv(torch.cat([x, c], dim=1))
        return self.norm(self.proj(self.pool(x).flatten(1)))


class PoseHead(nn.Module):
    """Latent -> normalized pose (x/10, y/10, cos psi, sin psi): an MLP with one hidden SiLU layer."""

    def __init__(self, latent: int, hidden: int = 128):
        super().__init__()
        self.net = mlp([latent, hidden, 4])

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        return self.net(z)


class SimNorm(nn.Module):
    """TD-MPC2's simplicial normalization: softmax over consecutive groups of ``group`` features."""

    def __init__(self, group: int = 8):
        super().__init__()
        self.group = group

    def forward(self, z: torch.Tensor) -> torch.Tensor:
        shape = z.shape
        if shape[-1] % self.group:
            raise ValueError(f"SimNorm needs a feature size divisible by {self.group}, got {shape[-1]}")
        return torch.softmax(z.view(*shape[:-1], -1, self.group), dim=-1).view(shape)

