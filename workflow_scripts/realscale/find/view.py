"""A photo's view (top, oblique or side) from the plate it shows.

A round plate seen at elevation e is an ellipse whose minor to major axis is sin e, whatever the
camera's distance. The view is the training photos' view kind whose elevation range's middle
lies nearest, so that a blend's reference part takes the correction of photos taken as this one
was: a food seen from above shows more of its area than from the side, and its correction is
smaller (docs/experiments.md#a-photos-view-from-its-plate).
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Mapping, Sequence

import numpy as np

from ..errors import ConfigError
from ..segment.ellipse import fit_outline_ellipse


@dataclass(frozen=True)
class PhotoView:
    """The view kind of a photo and the plate's measures it was read from."""

    view: str  # a key of the view ranges ("top", "oblique", "side")
    elevation_deg: float  # arcsin of the plate's minor / major axis
    plate_aspect: float

    def to_dict(self) -> dict:
        return {"view": self.view, "elevation_deg": round(self.elevation_deg, 1), "plate_aspect": round(self.plate_aspect, 3), "from": "plate"}


def plate_axes_px(plate_mask: np.ndarray) -> tuple[float, float] | None:
    """(major, minor) axes (pixels) of the ellipse fitted to a plate mask's rim (less where the
    photo crops it); None without a plate."""
    fitted = fit_outline_ellipse(plate_mask, rim=True) if plate_mask.any() else None
    if fitted is None:
        return None
    (_, _), (axis_a, axis_b), _ = fitted[1]
    return float(max(axis_a, axis_b)), float(min(axis_a, axis_b))


def view_ranges(photo_settings: Mapping) -> dict[str, tuple[float, float]]:
    """The elevation range (degrees) of each view kind of ``dataset.synthfood.photo``."""
    keys = {"top": "top_elevation_deg", "oblique": "elevation_deg", "side": "side_elevation_deg"}
    ranges = {}
    for view, key in keys.items():
        low, high = (float(v) for v in photo_settings[key])
        if not 0.0 <= low <= high <= 90.0:
            raise ConfigError(f"dataset.synthfood.photo.{key} must be [low, high] within 0-90 degrees, got {photo_settings[key]}")
        ranges[view] = (low, high)
    return ranges


def nearest_view(elevation_deg: float, ranges: Mapping[str, Sequence[float]]) -> str:
    """The view kind whose elevation range's middle lies nearest ``elevation_deg``: a correction
    is the mean over its kind's photos, so a photo at 77 degrees is more like the top photos
    (80-89.5) than the oblique ones (30-75, their middle at 52)."""
    return min(ranges, key=lambda view: abs(sum(ranges[view]) / 2.0 - elevation_deg))


def photo_view(plate_mask: np.ndarray, ranges: Mapping[str, Sequence[float]]) -> PhotoView | None:
    """The photo's view from its plate (a 0/1 mask); None where it shows none."""
    axes = plate_axes_px(plate_mask)
    if axes is None or axes[0] <= 0:
        return None
    aspect = min(1.0, axes[1] / axes[0])
    elevation = math.degrees(math.asin(aspect))
    return PhotoView(nearest_view(elevation, ranges), elevation, aspect)
