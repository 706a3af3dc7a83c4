"""Coloured Gaussian noise along a sequence: the planner's sampling noise (``flowmo.plan.planner``) and the
random-action mode's coloured commands (``flowmo.sim.episodes``).

It lives with the simulator so that the data's generation imports nothing of the planner.
"""

from __future__ import annotations

import numpy as np


def coloured_noise(rng: np.random.Generator, shape: tuple, beta: float) -> np.ndarray:
    """Gaussian noise of ``shape`` (..., Hp, 3), unit variance per step, with power spectrum 1/f^beta along
    the horizon (axis -2); beta = 0 is white noise, drawn exactly as ``rng.standard_normal(shape)``.

    Drawn in the frequency domain: independent complex Gaussian coefficients at the real FFT's
    frequencies f = k / Hp, scaled by f^(-beta/2) (the zero frequency by that of the lowest, 1 / Hp), and
    transformed back; the result is divided by its exact per-step standard deviation.
    """
    if beta == 0:
        return rng.standard_normal(shape)
    *lead, Hp, d = shape
    f = np.fft.rfftfreq(Hp)
    f[0] = 1.0 / Hp
    amp = f ** (-beta / 2.0)
    real = np.zeros(f.size, dtype=bool)  # coefficients a real signal has real: zero frequency and Nyquist
    real[0] = True
    real[-1] |= Hp % 2 == 0
    re = rng.standard_normal((*lead, d, f.size))
    im = np.where(real, 0.0, rng.standard_normal((*lead, d, f.size)))
    x = np.fft.irfft(amp * (re + 1j * im), n=Hp, axis=-1)
    # the exact variance of every step: a real coefficient adds amp^2 / Hp^2, a complex one 4 amp^2 / Hp^2
    var = (np.where(real, 1.0, 4.0) * amp ** 2).sum() / Hp ** 2
    return np.swapaxes(x / np.sqrt(var), -1, -2)
