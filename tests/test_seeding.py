import numpy as np
import pytest

from flowmo.seeding import int_seed_for, rng_for


def test_seeds_depend_on_identity_not_order():
    a = rng_for(1, "episode", "train", 3).random(4)
    rng_for(1, "episode", "train", 2).random(100)  # drawing another item changes nothing
    assert np.array_equal(a, rng_for(1, "episode", "train", 3).random(4))
    assert not np.array_equal(a, rng_for(1, "episode", "test", 3).random(4))
    assert not np.array_equal(a, rng_for(2, "episode", "train", 3).random(4))
    assert int_seed_for(1, "x") == int_seed_for(1, "x") != int_seed_for(1, "y")
    assert 0 <= int_seed_for(1, "x") < 2**63


def test_bad_identity_parts_are_refused():
    with pytest.raises(TypeError):
        rng_for(1, 2.5)
    with pytest.raises(ValueError):
        rng_for(1, -1)
