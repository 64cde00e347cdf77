"""The photo at the size the segmenters work at, and the pixel operations they share."""

from __future__ import annotations

from pathlib import Path

import cv2
import numpy as np
from scipy import ndimage

from ..errors import InputError
from ..io import load_image
from .boxes import Box
from .config import SegmentConfig


def load_small(photo_path: Path, config: SegmentConfig) -> tuple[np.ndarray, tuple[int, int]]:
    """The photo downsized to at most ``max_side`` pixels, and its full (H, W)."""
    photo = load_image(photo_path, mode="RGB")
    full = photo.shape[:2]
    factor = config.max_side / max(full)
    if factor < 1:
        size = (max(1, round(full[1] * factor)), max(1, round(full[0] * factor)))
        photo = cv2.resize(photo, size, interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(photo), full


def small_box(box: Box, full: tuple[int, int], small: tuple[int, int], photo_path: Path) -> Box:
    """The food box checked against the full photo, clipped to it, in the downsized photo's pixels."""
    x0, y0, x1, y1 = box
    height, width = full
    if x1 <= x0 or y1 <= y0:
        raise InputError(
            f"food box {box} of photo {photo_path} has zero area (need x0 < x1 and y0 < y1)", path=photo_path
        )
    if x1 < 0 or y1 < 0 or x0 >= width or y0 >= height:
        raise InputError(f"food box {box} lies outside photo {photo_path} ({width}x{height} px)", path=photo_path)
    sy, sx = small[0] / height, small[1] / width
    # clip, then scale; the box corners stay inclusive pixel indices
    return (
        min(small[1] - 1, int(max(0, x0) * sx)),
        min(small[0] - 1, int(max(0, y0) * sy)),
        min(small[1] - 1, int(np.ceil(min(width - 1, x1) * sx))),
        min(small[0] - 1, int(np.ceil(min(height - 1, y1) * sy))),
    )


def upsample(mask: np.ndarray, full: tuple[int, int]) -> np.ndarray:
    """A mask found on the downsized photo, at the full (H, W)."""
    if mask.shape == full:
        return mask
    return cv2.resize(mask.astype(np.float32), (full[1], full[0]), interpolation=cv2.INTER_LINEAR) > 0.5


def to_lab(photo: np.ndarray) -> np.ndarray:
    """CIE L*a*b* (L in 0..100, a and b signed) of an RGB uint8 photo."""
    return cv2.cvtColor(photo.astype(np.float32) / 255.0, cv2.COLOR_RGB2LAB)


def border_band(shape: tuple[int, ...], config: SegmentConfig) -> int:
    """Width in pixels of the border bands of an image of ``shape``: ``border_width`` of its shorter side."""
    return max(1, round(config.border_width * min(shape[:2])))


def border_bands(values: np.ndarray, band: int) -> list[np.ndarray]:
    """The four border bands of an (H, W, C) array, each as (N, C)."""
    channels = values.shape[2]
    return [
        values[:band].reshape(-1, channels),
        values[-band:].reshape(-1, channels),
        values[:, :band].reshape(-1, channels),
        values[:, -band:].reshape(-1, channels),
    ]


def largest_component_filled(mask: np.ndarray) -> np.ndarray:
    """The largest 8-connected foreground component, with its holes filled."""
    labels, count = ndimage.label(mask, structure=np.ones((3, 3), bool))
    if count == 0:
        return np.zeros_like(mask, dtype=bool)
    sizes = np.bincount(labels.ravel())[1:]
    return ndimage.binary_fill_holes(labels == (int(np.argmax(sizes)) + 1))
