"""The plate under the food: a wide, bright, uniformly coloured ellipse found in a photo."""

from __future__ import annotations

import os
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Iterator, Sequence

import cv2
import numpy as np
from scipy import ndimage

from .config import DEFAULT_SEGMENT_CONFIG, SegmentConfig
from .ellipse import fit_outline_ellipse
from .image import border_band, border_bands, load_small, to_lab, upsample

SIDE_VIEW_ASPECT = 0.5  # a plate's ellipse flatter than this (height / width) is seen from the side


@dataclass(frozen=True, eq=False)
class Plate:
    """A plate found in a photo: its colour, its fitted ellipse (bool mask) and its width."""

    colour: np.ndarray  # (a*, b*)
    radius: float  # a*b* distance (at the plate's lightness) within which a pixel has its colour
    lightness: float  # median L* of its pixels
    ellipse: np.ndarray
    major_px: float

    def distance(self, lab: np.ndarray) -> np.ndarray:
        """a*b* distance from the plate's colour, as if lit like the plate: a shadow scales a*
        and b* with L*, so shadows on the plate stay near it."""
        relit = lab[..., 1:] * (self.lightness / np.maximum(lab[..., 0], 1.0))[..., None]
        return np.linalg.norm(relit - self.colour, axis=2)

    def matches(self, lab: np.ndarray, config: SegmentConfig) -> np.ndarray:
        """Pixels of the plate's colour, shadows included; too dark to tell is not plate."""
        return (self.distance(lab) < self.radius) & (lab[..., 0] >= config.shadow_min_lightness)

    def shadow(self, lab: np.ndarray, config: SegmentConfig) -> np.ndarray:
        """On a white plate, pixels clearly darker than it whose a*b* stay within
        ``shadow_chroma`` of its colour: the food's shadow, tinted by the room's light (relit,
        the tint would grow). None on a coloured plate, where food of its hue would pass."""
        if not self.is_white(config):
            return np.zeros(lab.shape[:2], bool)
        near = np.linalg.norm(lab[..., 1:] - self.colour, axis=2) < config.shadow_chroma
        lightness = lab[..., 0]
        return near & (lightness < config.shadow_darkness * self.lightness) & (lightness >= config.shadow_min_lightness)

    def is_white(self, config: SegmentConfig = DEFAULT_SEGMENT_CONFIG) -> bool:
        """Its colour is neutral (a white or grey plate), not a coloured one."""
        return bool(np.hypot(*self.colour) < config.plate_neutral_chroma)

    @property
    def seen_from_side(self) -> bool:
        """Its ellipse is flat: the camera looks at the plate from the side."""
        rows, cols = self.ellipse.any(axis=1).sum(), self.ellipse.any(axis=0).sum()
        return bool(rows < SIDE_VIEW_ASPECT * cols)


def _border_share(hull: np.ndarray, height: int, width: int) -> float:
    """Share of a convex hull's perimeter that runs along the photo's edge."""
    points = hull.reshape(-1, 2).astype(float)
    nxt = np.roll(points, -1, axis=0)
    lengths = np.hypot(*(nxt - points).T)
    on_edge = np.zeros(len(points), bool)
    for axis, limit in ((0, width - 1), (1, height - 1)):
        for value in (0.0, float(limit)):
            on_edge |= (np.abs(points[:, axis] - value) <= 1) & (np.abs(nxt[:, axis] - value) <= 1)
    return float(lengths[on_edge].sum() / max(lengths.sum(), 1e-6))


def _ellipse_of(region: np.ndarray, config: SegmentConfig) -> tuple[np.ndarray, np.ndarray, float, float, float] | None:
    """(filled ellipse, convex hull, major axis in pixels, fit, border share) of ``region``, if its
    hull is elliptical and is not the table running off the photo's edge; else None. ``fit`` is
    the lesser share of hull and ellipse that lies within the other.

    "Elliptical" allows a few pixels' slack, so the thin ellipse of a plate seen from the
    side passes."""
    height, width = region.shape
    fitted = fit_outline_ellipse(region)
    border_share = 1.0 if fitted is None else _border_share(fitted[0], height, width)
    if border_share > config.plate_max_border_share:
        return None
    # a table seen from the side fills a whole edge of the photo; a plate cut off by it does not
    sides = (region[0], region[-1], region[:, 0], region[:, -1])
    if max(float(side.mean()) for side in sides) > config.plate_max_edge_cover:
        return None
    hull, ((cx, cy), (axis_a, axis_b), angle) = fitted
    major = float(max(axis_a, axis_b))
    if not (np.isfinite([cx, cy, axis_a, axis_b]).all() and min(axis_a, axis_b) > 2):
        return None
    if major > config.plate_max_major * max(height, width):
        return None
    hull_mask = np.zeros((height, width), np.uint8)
    cv2.fillConvexPoly(hull_mask, hull, 1)
    # drawn on a canvas twice the size, so the part of a plate cut off by the photo's edge counts
    canvas = np.zeros((2 * height, 2 * width), np.uint8)
    centre = (int(round(cx + width / 2)), int(round(cy + height / 2)))
    cv2.ellipse(canvas, centre, (int(round(axis_a / 2)), int(round(axis_b / 2))), angle, 0, 360, 1, -1)
    ellipse = canvas[height // 2 : height // 2 + height, width // 2 : width // 2 + width]
    if ellipse.sum() < config.plate_min_inside * canvas.sum():
        return None
    slack = max(1, round(config.plate_fit_slack * max(height, width)))
    kernel = cv2.getStructuringElement(cv2.MORPH_ELLIPSE, (2 * slack + 1, 2 * slack + 1))
    hull_in_ellipse = (hull_mask & cv2.dilate(ellipse, kernel)).sum() / max(1, hull_mask.sum())
    ellipse_in_hull = (ellipse & cv2.dilate(hull_mask, kernel)).sum() / max(1, ellipse.sum())
    fit = float(min(hull_in_ellipse, ellipse_in_hull))
    if fit < config.plate_min_fit:
        return None
    return ellipse.astype(bool), hull_mask.astype(bool), major, fit, border_share


def _edges(lab: np.ndarray, config: SegmentConfig) -> np.ndarray:
    """Pixels on a strong colour edge (Lab gradient, units per pixel), which split plate from table."""
    gx = cv2.Sobel(lab, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(lab, cv2.CV_32F, 0, 1, ksize=3)
    return np.sqrt((gx**2 + gy**2).sum(axis=2)) / 8 > config.plate_edge


def _plate_regions(masks: list[np.ndarray], min_pixels: float, per_mask: int = 3) -> list[np.ndarray]:
    """Plate candidates in each mask (opened): its few largest components with at least
    ``min_pixels``, and the union of those near the largest's size (a plate seen from the side
    falls apart into pieces left and right of the food)."""
    regions = []
    for mask in masks:
        labels, _ = ndimage.label(ndimage.binary_opening(mask))
        sizes = np.bincount(labels.ravel())[1:]
        order = np.argsort(sizes)[::-1][:per_mask]
        regions += [labels == index + 1 for index in order if sizes[index] >= min_pixels]
        pieces = [index for index in order if sizes[index] >= 0.2 * sizes[order[0]]]
        if len(pieces) > 1 and sizes[pieces].sum() >= min_pixels:
            regions.append(np.isin(labels, np.asarray(pieces) + 1))
    return regions


def _boundary_contrast(lab: np.ndarray, region: np.ndarray, config: SegmentConfig) -> float:
    """Lab distance (L weighted) between the colour just inside a region's edge and just outside:
    a plate stands out from the table; a patch of table in brighter light fades into it."""
    inside = region & ~ndimage.binary_erosion(region, iterations=3)
    outside = ndimage.binary_dilation(region, iterations=6) & ~ndimage.binary_dilation(region, iterations=2)
    if not inside.any() or not outside.any():
        return 0.0
    weights = np.array([config.lightness_weight, 1.0, 1.0])
    return float(np.linalg.norm((np.median(lab[inside], axis=0) - np.median(lab[outside], axis=0)) * weights))


def _colour_peaks(
    chroma: np.ndarray, min_pixels: float, config: SegmentConfig
) -> Iterator[tuple[np.ndarray, float]]:
    """(a*b* colour, radius) of each candidate plate colour, most common first: the peaks of the
    histogram of ``chroma`` (N, 2), each cleared with its surroundings before the next is taken."""
    edges = np.arange(-100.0, 100.0 + 1e-6, config.plate_colour_radius / 2)
    hist, _, _ = np.histogram2d(chroma[:, 0], chroma[:, 1], bins=(edges, edges))
    hist = ndimage.uniform_filter(hist, size=3, mode="constant")
    centres = (edges[:-1] + edges[1:]) / 2
    for _ in range(config.plate_candidates):
        peak = np.unravel_index(int(np.argmax(hist)), hist.shape)
        if hist[peak] * 9 < min_pixels / 4:  # too few pixels left to be a plate
            return
        colour = np.array([centres[peak[0]], centres[peak[1]]])
        # a saturated colour spreads more with shading, so its radius grows with its chroma
        radius = config.plate_colour_radius * max(1.0, float(np.hypot(*colour)) / config.plate_radius_chroma)
        hist[np.hypot(centres[:, None] - colour[0], centres[None, :] - colour[1]) < 2 * radius] = 0
        yield colour, radius


#: What the plate scorer (:mod:`realscale.find.plates`) reads of each candidate, in this order.
CANDIDATE_FEATURES = (
    "major_share",  # its ellipse's major axis / the photo's longer side
    "ellipse_share",  # its ellipse's area / the photo's
    "held_share",  # share of its hull that is not its colour (the food on it)
    "contrast",  # Lab distance across its edge
    "neutral",  # 1 for a white or grey plate
    "lightness",  # median L* of its pixels
    "chroma",  # a*b* distance of its colour from grey
    "aspect",  # its ellipse's height / width in the photo
    "fit",  # how closely its hull follows its ellipse
    "border_share",  # share of its outline along the photo's edge
)


@dataclass(frozen=True, eq=False)
class PlateCandidate:
    """A region that passes every test of a plate: the plate, its rank, and what a scorer reads."""

    plate: Plate
    rank: float  # the ellipse's width, a coloured plate's shrunk by plate_colour_width_margin
    features: np.ndarray  # CANDIDATE_FEATURES


def plate_candidates(photo: np.ndarray, config: SegmentConfig = DEFAULT_SEGMENT_CONFIG) -> list[PlateCandidate]:
    """Every large, uniformly coloured, bright, elliptical region with food on it (``photo`` is
    RGB uint8), in the order found.

    Candidate colours are the peaks of the (a*, b*) histogram of bright pixels; a white and
    a red plate are each one peak. Strong edges cut a plate from a table of its colour.
    "Food on it" is what its convex hull holds that is not its colour: the food inside it
    seen from above, the notch the food cuts seen from the side. A round food holds nothing,
    so a coloured candidate (which could be an apple) must hold more. A plate's edge stands
    out from what lies beyond it.
    """
    height, width = photo.shape[:2]
    lab = to_lab(cv2.GaussianBlur(photo, (0, 0), 1.5))
    chroma = lab[..., 1:]
    table = np.median(np.concatenate(border_bands(chroma, border_band(photo.shape, config))), axis=0)
    bright = lab[..., 0] > config.plate_min_lightness
    smooth = bright & ~_edges(lab, config)
    found: list[PlateCandidate] = []
    min_pixels = config.plate_min_fraction * height * width
    for colour, radius in _colour_peaks(chroma[bright], min_pixels, config):
        same = bright & (np.linalg.norm(chroma - colour, axis=2) < radius)
        colour = np.median(chroma[same], axis=0)
        same = bright & (np.linalg.norm(chroma - colour, axis=2) < radius)
        neutral = float(np.hypot(*colour)) < config.plate_neutral_chroma
        if not neutral and np.linalg.norm(table - colour) < 2 * config.plate_colour_radius:
            continue  # the table's own colour
        lit = lab[..., 0] > np.median(lab[..., 0][same]) - config.plate_dark_step
        for region in _plate_regions([same, same & smooth, same & lit], min_pixels):
            candidate = _candidate(lab, region, colour, radius, neutral, config)
            if candidate is not None:
                found.append(candidate)
    return found


def _candidate(
    lab: np.ndarray, region: np.ndarray, colour: np.ndarray, radius: float, neutral: bool, config: SegmentConfig
) -> PlateCandidate | None:
    """The plate candidate of one region of the plate's colour, or None where a test fails."""
    height, width = region.shape
    fitted = _ellipse_of(ndimage.binary_fill_holes(region), config)
    if fitted is None:
        return None
    ellipse, hull, major, fit, border_share = fitted
    held = (ndimage.binary_opening(hull & ~region, iterations=2)).sum() / hull.sum()
    least = config.plate_min_food_share if neutral else config.plate_colour_min_food_share
    if not least <= held <= config.plate_max_food_share:
        return None  # nothing on it (a food, a patch of table), or mostly not plate
    if not neutral and ellipse.sum() < config.plate_colour_min_fraction * height * width:
        return None
    contrast = _boundary_contrast(lab, region, config)
    if contrast < config.plate_min_contrast:
        return None  # a patch of table in other light, not an object on it
    lightness = float(np.median(lab[..., 0][region]))
    plate = Plate(colour, radius, lightness, ellipse, major)
    rows, cols = ellipse.any(axis=1).sum(), ellipse.any(axis=0).sum()
    features = np.array([
        major / max(height, width), ellipse.mean(), held, contrast, float(neutral), lightness,
        float(np.hypot(*colour)), rows / max(cols, 1), fit, border_share,
    ])
    # white plates are the common case: a coloured one must be clearly wider to win
    return PlateCandidate(plate, major if neutral else major / config.plate_colour_width_margin, features)


def widest_plate(candidates: Sequence[PlateCandidate]) -> Plate | None:
    """The widest candidate (the first, where two are as wide), since a plate is wider than the
    food on it; None if there is none."""
    return max(candidates, key=lambda c: c.rank).plate if candidates else None


def find_plate(photo: np.ndarray, config: SegmentConfig = DEFAULT_SEGMENT_CONFIG) -> Plate | None:
    """The plate: the :func:`widest_plate` of :func:`plate_candidates`; None if there is none."""
    return widest_plate(plate_candidates(photo, config))


def plate_in_photo(
    photo_path: str | os.PathLike, config: SegmentConfig = DEFAULT_SEGMENT_CONFIG
) -> tuple[np.ndarray, bool] | None:
    """The plate of a photo file as a full-size bool mask of its fitted ellipse, and whether it is
    white; None if :func:`find_plate` finds none. Found at ``plate_max_side`` pixels, then upsampled."""
    small, full = load_small(Path(photo_path), replace(config, max_side=config.plate_max_side))
    plate = find_plate(small, config)
    if plate is None:
        return None
    return upsample(plate.ellipse, full), plate.is_white(config)
