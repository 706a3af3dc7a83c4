"""Intervals (flowmo.stats) against published values."""

import numpy as np
import pytest

from flowmo.stats import wilson


def test_wilson_interval_matches_its_closed_form_values():
    # Wilson (1927) intervals at 95 %: 0/10 -> [0, 0.2775], 5/10 -> [0.2366, 0.7634], 10/10 -> [0.7225, 1]
    lo, hi = wilson(np.array([0, 5, 10]), 10)
    np.testing.assert_allclose(lo, [0.0, 0.2366, 0.7225], atol=1e-4)
    np.testing.assert_allclose(hi, [0.2775, 0.7634, 1.0], atol=1e-4)
    lo, hi = wilson(1950, 2000)
    assert lo < 0.975 < hi and hi - lo == pytest.approx(0.0138, abs=5e-4), "narrow at the paper's 2,000 episodes"
