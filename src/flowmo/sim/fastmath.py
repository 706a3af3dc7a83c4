"""Cosine and sine of float64 arrays through torch's vectorized kernels.

On CPUs without AVX-512 numpy's float64 ``cos``/``sin`` fall back to scalar
libm, about 15x slower than torch's SLEEF kernels (8,192 values: ~100 us vs
~7 us here), and they dominate the simulator's derivative.  Results agree
with numpy's to within one ulp and are deterministic.  ``from_numpy`` and
``.numpy()`` share memory, so the wrappers add no copies; arrays of fewer
than ``SMALL`` values stay in numpy.
"""

from __future__ import annotations

import numpy as np

#: Torch serves only the simulator's per-vehicle vectors: 1-D arrays of at least SMALL values.
#: Smaller arrays and grids (flow fields on (..., K) or image-like grids) stay in numpy, so small
#: simulations (a planning cell's 50 episodes under a LOS controller) and flow sampling never
#: import torch.  Which kernel serves an array depends only on its shape: results stay
#: deterministic.
SMALL = 512


def _use_torch(x: np.ndarray) -> bool:
    return x.ndim == 1 and x.size >= SMALL


def _torch():
    import torch

    return torch


def cos(x) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    return _torch().cos(_torch().from_numpy(x)).numpy() if _use_torch(x) else np.cos(x)


def sin(x) -> np.ndarray:
    x = np.asarray(x, dtype=np.float64)
    return _torch().sin(_torch().from_numpy(x)).numpy() if _use_torch(x) else np.sin(x)
