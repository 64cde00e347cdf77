"""The one place that seeds every random generator."""

from __future__ import annotations

import hashlib

import numpy as np


def stable_seed(*parts: object) -> int:
    """A 32-bit seed derived from ``parts``; stable across processes and Python versions."""
    digest = hashlib.sha256("\x1f".join(str(p) for p in parts).encode()).digest()
    return int.from_bytes(digest[:4], "little")


def rng_for(*parts: object) -> np.random.Generator:
    """A numpy Generator seeded from ``parts`` (e.g. base seed, item id, frame id)."""
    return np.random.default_rng(stable_seed(*parts))
