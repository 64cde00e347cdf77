"""The one place that seeds every random generator."""

from __future__ import annotations

import hashlib
import random

import numpy as np


def stable_seed(*parts: object) -> int:
    """A 32-bit seed derived from ``parts``; stable across processes and Python versions."""
    digest = hashlib.sha256("\x1f".join(str(p) for p in parts).encode()).digest()
    return int.from_bytes(digest[:4], "little")


def rng_for(*parts: object) -> np.random.Generator:
    """A numpy Generator seeded from ``parts`` (e.g. base seed, item id, frame id)."""
    return np.random.default_rng(stable_seed(*parts))


def set_seed(seed: int) -> None:
    """Seed python, numpy and (if imported) torch; on a GPU also make torch deterministic.

    The CPU kernels the scale model uses (linear, ReLU, dropout, Adam) are deterministic
    already, and the switch costs some 3 s per process: it imports torch's compiler.
    """
    random.seed(seed)
    np.random.seed(seed % (2**32))
    try:
        import torch
    except ImportError:
        return
    torch.manual_seed(seed)
    if torch.cuda.is_available():
        torch.use_deterministic_algorithms(True, warn_only=True)
