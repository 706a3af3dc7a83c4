"""The one seeding block: every random generator of the artifact is derived here.

A seed is a function of the master seed and the *identity* of the item it is
for (for example ``("episode", "train", 17)`` or ``("cell", method, boat, task,
family)``), never of the order in which jobs happen to run.  Identities are
hashed into 64-bit words and fed to ``numpy.random.SeedSequence``, whose
output streams for different identities are independent.
"""

from __future__ import annotations

import hashlib

import numpy as np


def _word(part) -> int:
    if isinstance(part, (bool, np.bool_)):
        raise TypeError("seed identity parts must be str or int, not bool")
    if isinstance(part, (int, np.integer)):
        if part < 0:
            raise ValueError(f"seed identity integers must be non-negative, got {part}")
        return int(part)
    if isinstance(part, str):
        return int.from_bytes(hashlib.sha256(part.encode()).digest()[:8], "little")
    raise TypeError(f"seed identity parts must be str or int, got {type(part).__name__}")


def seed_sequence(master: int, *identity) -> np.random.SeedSequence:
    """SeedSequence for the item ``identity`` under the master seed."""
    return np.random.SeedSequence([_word(master), *(_word(p) for p in identity)])


def rng_for(master: int, *identity) -> np.random.Generator:
    """A fresh PCG64 generator for the item ``identity`` under the master seed."""
    return np.random.Generator(np.random.PCG64(seed_sequence(master, *identity)))


def int_seed_for(master: int, *identity) -> int:
    """A 63-bit integer seed (for torch and other libraries) for ``identity``."""
    return int(seed_sequence(master, *identity).generate_state(1, np.uint64)[0] >> np.uint64(1))


def for_train_seed(train_seed: int, *identity) -> tuple:
    """``identity`` under training seed ``train_seed`` (``train.seeds``): unchanged for seed 0, so that a one-seed
    run is the artifact's single run bit for bit, else with ``("train-seed", train_seed)`` appended. A training
    seed changes a training's own generators (initialization, batch order, training noise) and nothing else."""
    return identity if int(train_seed) == 0 else (*identity, "train-seed", int(train_seed))
