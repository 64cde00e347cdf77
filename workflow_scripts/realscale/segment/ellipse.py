"""The ellipse fitted to a plate's outline, for the plate finder and for the plate as a scale."""

from __future__ import annotations

import math

import cv2
import numpy as np

MIN_ELLIPSE_POINTS = 5  # cv2.fitEllipse needs at least five points
BORDER_MARGIN_PX = 0.5  # outline points this close to the image edge are crop, not rim

#: cv2's rotated rectangle: ((cx, cy), (axis_a, axis_b), angle in degrees), full axis lengths.
RotatedRect = tuple[tuple[float, float], tuple[float, float], float]


def fit_outline_ellipse(mask: np.ndarray, *, rim: bool = False) -> tuple[np.ndarray, RotatedRect] | None:
    """(convex hull, fitted ellipse) of the outer outline of a 2-D 0/1 mask, in pixels; None when
    the hull has fewer than five points (an empty mask has none).

    ``rim=False``, a plate candidate that may lie in pieces: the hull of every outer contour,
    fitted through its corners. ``rim=True``, a plate's mask as a measure: the hull of the largest
    contour, its edges densified so long straight chords across an occluded rim weigh like arcs,
    less the points along the image's edge, where the photo crops the plate.
    """
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None
    hull = cv2.convexHull(max(contours, key=cv2.contourArea) if rim else np.concatenate(contours))
    if len(hull) < MIN_ELLIPSE_POINTS:
        return None
    return hull, cv2.fitEllipse(_rim_points(hull, mask.shape) if rim else hull)


def _rim_points(hull: np.ndarray, shape: tuple[int, ...]) -> np.ndarray:
    """The hull's outline every pixel, without the points on the image's edge (kept if too few remain)."""
    points = _densify(hull.reshape(-1, 2).astype(np.float64))
    height, width = shape[:2]
    inside = (
        (points[:, 0] > BORDER_MARGIN_PX)
        & (points[:, 0] < width - 1 - BORDER_MARGIN_PX)
        & (points[:, 1] > BORDER_MARGIN_PX)
        & (points[:, 1] < height - 1 - BORDER_MARGIN_PX)
    )
    if inside.sum() >= MIN_ELLIPSE_POINTS:
        points = points[inside]
    return points.astype(np.float32)


def _densify(polygon: np.ndarray, step_px: float = 1.0) -> np.ndarray:
    closed = np.vstack([polygon, polygon[:1]])
    out = []
    for start, end in zip(closed[:-1], closed[1:]):
        count = max(1, int(math.ceil(np.linalg.norm(end - start) / step_px)))
        fractions = np.arange(count)[:, None] / count
        out.append(start + fractions * (end - start))
    return np.vstack(out)
