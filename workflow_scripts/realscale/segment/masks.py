"""Mask files and the check every mask passes: any value > 0 is foreground."""

from __future__ import annotations

import os

import numpy as np

from ..errors import InputError
from ..io import load_image, save_image
from .config import DEFAULT_SEGMENT_CONFIG, SegmentConfig


def load_mask(path: str | os.PathLike) -> np.ndarray:
    """Read a mask image (grey, RGB or RGBA colour channels); any value > 0 is foreground."""
    return load_image(path, mode="RGB").max(axis=2) > 0


def save_mask(mask: np.ndarray, path: str | os.PathLike) -> None:
    """Write a boolean mask as a uint8 0/255 PNG, atomically."""
    save_image(path, np.where(np.asarray(mask, bool), 255, 0).astype(np.uint8))


def validate_mask(
    mask: np.ndarray, path: str | os.PathLike | None, config: SegmentConfig = DEFAULT_SEGMENT_CONFIG
) -> np.ndarray:
    """Refuse an empty mask or one covering (almost) the whole image; return it as bool."""
    mask = np.asarray(mask, bool)
    if mask.ndim != 2 or mask.size == 0:
        raise InputError(f"mask from {path} is not a 2-D image (shape {mask.shape})", path=path)
    fraction = float(mask.mean())
    if fraction < config.min_foreground_fraction:
        raise InputError(
            f"mask from {path} is empty ({fraction:.2%} foreground, need at least "
            f"{config.min_foreground_fraction:.2%})",
            path=path,
        )
    if fraction > config.max_foreground_fraction:
        raise InputError(
            f"mask from {path} covers the whole image ({fraction:.2%} foreground, at most "
            f"{config.max_foreground_fraction:.2%} allowed)",
            path=path,
        )
    return mask
