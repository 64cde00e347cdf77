"""Photo -> foreground mask, as a small registry of segmenters.

``segment(name, photo_path, ...)`` returns a boolean (H, W) mask at the photo's
resolution, already checked by :func:`validate_mask`.

- ``provided``: the given mask file (grey or RGB, any value > 0 is foreground),
  or else the photo's alpha channel.
- ``alpha``: the photo's alpha channel only.
- ``grabcut``: OpenCV GrabCut; needs no weights. Given a food box it starts from
  that box (outside: sure background, inside: probable food). Without one it finds
  the plate (a wide, bright, uniformly coloured ellipse), takes what differs from
  the plate on or over it as the food, and starts from that.
- ``sam``: Segment Anything from a local checkpoint (``params["checkpoint"]``),
  prompted with the food box, else with the box around GrabCut's unprompted food.

All learned/iterative segmenters keep the largest connected component and fill
its holes, since a plate of food is photographed as one blob.
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from PIL import Image

from .errors import ConfigError, InputError
from .io import load_image, read_json, save_image

Log = Callable[[str], None]

# cv2 and scipy.ndimage (~0.45 s) are imported inside the segmenters that use them: the jobs
# that only read or check masks (item checks, given masks, alpha) never load them.


@dataclass(frozen=True)
class SegmentConfig:
    """Defaults shared by the segmenters (fractions are of the image area or side)."""

    min_foreground_fraction: float = 0.001  # below this the mask is "empty"
    max_foreground_fraction: float = 0.98  # above this the mask is "the whole image"
    max_side: int = 512  # photos are segmented at most this large (pixels), then upsampled
    plate_max_side: int = 320  # plates are found at most this large: 1 px is 0.3% of the scale
    centre_box_margin: float = 0.15  # centre box leaves this share of each side as background
    salient_box_padding: float = 0.1  # unprompted food box grows by this share of its size
    border_width: float = 0.02  # this share of each side is sure background
    grabcut_iterations: int = 5
    # unprompted GrabCut: the plate (white, or coloured and big) and the food on it
    plate_colour_radius: float = 10.0  # a*b* distance within which a pixel has the plate's colour ...
    plate_radius_chroma: float = 20.0  # ... growing in proportion above this plate chroma
    plate_min_lightness: float = 35.0  # L*: plates are bright
    plate_dark_step: float = 20.0  # plate pieces are at most this much darker (L*) than its median
    shadow_min_lightness: float = 15.0  # L*: darker than this is not a shadow on the plate
    plate_neutral_chroma: float = 12.0  # a white plate's a*b* chroma is below this
    plate_min_fraction: float = 0.015  # a plate's own pixels cover at least this share of the photo
    plate_colour_min_fraction: float = 0.04  # a coloured plate's ellipse covers at least this share
    plate_min_fit: float = 0.9  # the plate's hull and its fitted ellipse lie this much within ...
    plate_fit_slack: float = 0.01  # ... this share of the side of each other
    plate_min_inside: float = 0.6  # share of the fitted ellipse that must lie inside the photo
    plate_max_border_share: float = 0.5  # a plate's outline runs along the photo's edge at most this much
    plate_max_edge_cover: float = 0.8  # ... and covers at most this share of any one edge
    plate_max_major: float = 1.3  # its ellipse is at most this many times the photo's longer side
    plate_min_contrast: float = 8.0  # Lab distance between a plate's edge and what lies just outside
    plate_edge: float = 5.0  # Lab gradient (per pixel) that parts a plate from a table of its colour
    plate_min_food_share: float = 0.03  # share of a white plate's hull that holds food ...
    plate_colour_min_food_share: float = 0.06  # ... of a coloured plate's ...
    plate_max_food_share: float = 0.7  # ... and at most, of any plate's
    plate_colour_width_margin: float = 1.2  # a coloured plate beats a white one only this much wider
    plate_candidates: int = 6  # colour peaks tried as the plate
    plate_zone: float = 0.02  # "on the plate": within its ellipse grown by this share of the side
    side_view_height: float = 0.5  # food may rise above a plate seen from the side this share of its width,
    side_view_reach: float = 0.35  # ... within this share of its width either side of its centre
    off_plate_ratio: float = 0.25  # a blob off the plate wins only if 1/this bigger than those on it
    table_distance: float = 12.0  # Lab distance (L weighted) from every border band's colour
    lightness_weight: float = 0.5  # shading changes L* more than colour
    seed: int = 0  # OpenCV's RNG seed for GrabCut's GMM initialisation
    sam_model_type: str = "vit_b"
    sam_device: str = "cpu"


DEFAULT_SEGMENT_CONFIG = SegmentConfig()

Box = tuple[int, int, int, int]  # (x0, y0, x1, y1), inclusive photo pixels
Segmenter = Callable[[Path, "Path | None", "Box | None", SegmentConfig, dict], np.ndarray]


def _config_from(params: dict[str, Any] | None) -> tuple[SegmentConfig, dict[str, Any]]:
    """Split ``params`` into SegmentConfig overrides and backend-specific extras."""
    params = dict(params or {})
    names = {f.name for f in fields(SegmentConfig)}
    overrides = {k: params.pop(k) for k in list(params) if k in names}
    return replace(DEFAULT_SEGMENT_CONFIG, **overrides), params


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


def largest_component_filled(mask: np.ndarray) -> np.ndarray:
    """The largest 8-connected foreground component, with its holes filled."""
    from scipy import ndimage  # deferred: see the imports

    labels, count = ndimage.label(mask, structure=np.ones((3, 3), bool))
    if count == 0:
        return np.zeros_like(mask, dtype=bool)
    sizes = np.bincount(labels.ravel())[1:]
    return ndimage.binary_fill_holes(labels == (int(np.argmax(sizes)) + 1))


def _photo_alpha(photo_path: Path) -> np.ndarray:
    load_image(photo_path)  # decodes, or raises an InputError naming the photo
    with Image.open(photo_path) as image:
        has_alpha = "A" in image.getbands() or "transparency" in image.info
    if not has_alpha:
        raise InputError(
            f"photo {photo_path} has no alpha channel and no mask file was given; "
            "give a mask, or use segmenter 'grabcut' or 'sam'",
            path=photo_path,
        )
    return load_image(photo_path, mode="RGBA")[..., 3] > 0


def _segment_provided(
    photo_path: Path, mask_path: Path | None, box: Box | None, config: SegmentConfig, extra: dict
) -> np.ndarray:
    if mask_path is None:
        return _photo_alpha(photo_path)
    mask = load_mask(mask_path)
    photo_shape = load_image(photo_path).shape[:2]
    if mask.shape != photo_shape:
        raise InputError(
            f"mask {mask_path} is {mask.shape[1]}x{mask.shape[0]} px but photo {photo_path} "
            f"is {photo_shape[1]}x{photo_shape[0]} px",
            path=mask_path,
        )
    return mask


def _segment_alpha(
    photo_path: Path, mask_path: Path | None, box: Box | None, config: SegmentConfig, extra: dict
) -> np.ndarray:
    return _photo_alpha(photo_path)


def parse_box(text: str | None) -> Box | None:
    """A food box from its "x0,y0,x1,y1" text (pixels); None for an empty text.

    Numbers may be decimals (they are rounded); anything else is refused with the text.
    """
    if text is None or not str(text).strip():
        return None
    parts = str(text).replace(" ", "").split(",")
    try:
        values = [float(part) for part in parts]
    except ValueError:
        values = []
    if len(values) != 4 or not all(np.isfinite(values)):
        raise InputError(f"food box {text!r} is not four numbers 'x0,y0,x1,y1' (pixels)")
    x0, y0, x1, y1 = (int(round(v)) for v in values)
    return x0, y0, x1, y1


def box_text(values: Sequence[float]) -> str:
    """A box as the frame tables carry it: ``"x0,y0,x1,y1"`` in whole pixels."""
    return ",".join(str(int(round(float(v)))) for v in values)


def checked_box(text: str, where, item: str | None, column: str) -> str:
    """A user's ``x0,y0,x1,y1`` box in pixels, normalized; "" is no box; a malformed or empty box is an error."""
    text = str(text).strip()
    if not text:
        return ""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 4 or not all(math.isfinite(v) for v in values):
        raise InputError(f"{column} {text!r} in {where} is not four numbers x0,y0,x1,y1 (pixels)", path=where, item=item)
    x0, y0, x1, y1 = values
    if min(values) < 0 or x1 <= x0 or y1 <= y0:
        raise InputError(
            f"{column} {text!r} in {where} has no area or lies outside the photo (need 0 <= x0 < x1, 0 <= y0 < y1)",
            path=where,
            item=item,
        )
    return box_text(values)


def scaled_box(box: Box, original_size: Sequence[int], photo_size: Sequence[int]) -> Box:
    """A box in a user's original photo (pixels), in the prepared photo's pixels, which may be
    downscaled (sizes are width, height)."""
    factor = photo_size[0] / original_size[0]
    return tuple(int(round(v * factor)) for v in box)


def _load_small(photo_path: Path, config: SegmentConfig) -> tuple[np.ndarray, tuple[int, int]]:
    """The photo downsized to at most ``max_side`` pixels, and its full (H, W)."""
    import cv2  # deferred: see the imports

    photo = load_image(photo_path, mode="RGB")
    full = photo.shape[:2]
    factor = config.max_side / max(full)
    if factor < 1:
        size = (max(1, round(full[1] * factor)), max(1, round(full[0] * factor)))
        photo = cv2.resize(photo, size, interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(photo), full


def _small_box(box: Box, full: tuple[int, int], small: tuple[int, int], photo_path: Path) -> Box:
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


def _upsample(mask: np.ndarray, full: tuple[int, int]) -> np.ndarray:
    import cv2  # deferred: see the imports

    if mask.shape == full:
        return mask
    return cv2.resize(mask.astype(np.float32), (full[1], full[0]), interpolation=cv2.INTER_LINEAR) > 0.5


def _lab(photo: np.ndarray) -> np.ndarray:
    """CIE L*a*b* (L in 0..100, a and b signed) of an RGB uint8 photo."""
    import cv2  # deferred: see the imports

    return cv2.cvtColor(photo.astype(np.float32) / 255.0, cv2.COLOR_RGB2LAB)


def _border(values: np.ndarray, band: int) -> list[np.ndarray]:
    """The four border bands of an (H, W, C) array, each as (N, C)."""
    channels = values.shape[2]
    return [
        values[:band].reshape(-1, channels),
        values[-band:].reshape(-1, channels),
        values[:, :band].reshape(-1, channels),
        values[:, -band:].reshape(-1, channels),
    ]


def _salient_blob(photo: np.ndarray, config: SegmentConfig) -> np.ndarray:
    """Largest blob whose colour is far from the median border colour (Otsu threshold)."""
    import cv2  # deferred: see the imports

    height, width = photo.shape[:2]
    lab = cv2.cvtColor(photo, cv2.COLOR_RGB2LAB).astype(np.float32)
    band = max(1, round(config.border_width * min(height, width)))
    distance = np.linalg.norm(lab - np.median(np.concatenate(_border(lab, band)), axis=0), axis=2)
    distance = cv2.GaussianBlur(distance, (0, 0), sigmaX=max(1.0, 0.01 * max(height, width)))
    scaled = np.clip(distance / max(float(distance.max()), 1e-6) * 255, 0, 255).astype(np.uint8)
    _, salient = cv2.threshold(scaled, 0, 1, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    return largest_component_filled(salient.astype(bool))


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


def _ellipse_of(region: np.ndarray, config: SegmentConfig) -> tuple[np.ndarray, np.ndarray, float] | None:
    """(filled ellipse, convex hull, major axis in pixels) of ``region``, if its hull is elliptical
    and is not the table running off the photo's edge; else None.

    "Elliptical" allows a few pixels' slack, so the thin ellipse of a plate seen from the
    side passes."""
    import cv2  # deferred: see the imports

    height, width = region.shape
    contours, _ = cv2.findContours(region.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        return None
    hull = cv2.convexHull(np.concatenate(contours))
    if len(hull) < 5 or _border_share(hull, height, width) > config.plate_max_border_share:
        return None
    # a table seen from the side fills a whole edge of the photo; a plate cut off by it does not
    sides = (region[0], region[-1], region[:, 0], region[:, -1])
    if max(float(side.mean()) for side in sides) > config.plate_max_edge_cover:
        return None
    (cx, cy), (axis_a, axis_b), angle = cv2.fitEllipse(hull)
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
    if min(hull_in_ellipse, ellipse_in_hull) < config.plate_min_fit:
        return None
    return ellipse.astype(bool), hull_mask.astype(bool), major


def _edges(lab: np.ndarray, config: SegmentConfig) -> np.ndarray:
    """Pixels on a strong colour edge (Lab gradient, units per pixel), which split plate from table."""
    import cv2  # deferred: see the imports

    gx = cv2.Sobel(lab, cv2.CV_32F, 1, 0, ksize=3)
    gy = cv2.Sobel(lab, cv2.CV_32F, 0, 1, ksize=3)
    return np.sqrt((gx**2 + gy**2).sum(axis=2)) / 8 > config.plate_edge


def _side_colours(lab: np.ndarray, config: SegmentConfig) -> np.ndarray:
    """Median Lab colour of each of the four border bands (the table, or the wall behind)."""
    height, width = lab.shape[:2]
    band = max(1, round(config.border_width * min(height, width)))
    return np.array([np.median(side, axis=0) for side in _border(lab, band)])


def _plate_regions(masks: list[np.ndarray], min_pixels: float, per_mask: int = 3) -> list[np.ndarray]:
    """Plate candidates in each mask (opened): its few largest components with at least
    ``min_pixels``, and the union of those near the largest's size (a plate seen from the side
    falls apart into pieces left and right of the food)."""
    from scipy import ndimage  # deferred: see the imports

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
    from scipy import ndimage  # deferred: see the imports

    inside = region & ~ndimage.binary_erosion(region, iterations=3)
    outside = ndimage.binary_dilation(region, iterations=6) & ~ndimage.binary_dilation(region, iterations=2)
    if not inside.any() or not outside.any():
        return 0.0
    weights = np.array([config.lightness_weight, 1.0, 1.0])
    return float(np.linalg.norm((np.median(lab[inside], axis=0) - np.median(lab[outside], axis=0)) * weights))


def find_plate(photo: np.ndarray, config: SegmentConfig = DEFAULT_SEGMENT_CONFIG) -> Plate | None:
    """The plate: the widest large, uniformly coloured, bright, elliptical region with food on it
    (``photo`` is RGB uint8).

    Candidate colours are the peaks of the (a*, b*) histogram of bright pixels; a white and
    a red plate are each one peak. Strong edges cut a plate from a table of its colour.
    "Food on it" is what its convex hull holds that is not its colour: the food inside it
    seen from above, the notch the food cuts seen from the side. A round food holds nothing,
    so a coloured candidate (which could be an apple) must hold more. A plate's edge stands
    out from what lies beyond it. The widest candidate wins, since a plate is wider than the
    food on it (a coloured one must be clearly wider than a white one). None if none passes.
    """
    import cv2  # deferred: see the imports
    from scipy import ndimage  # deferred: see the imports

    height, width = photo.shape[:2]
    lab = _lab(cv2.GaussianBlur(photo, (0, 0), 1.5))
    chroma = lab[..., 1:]
    band = max(1, round(config.border_width * min(height, width)))
    table = np.median(np.concatenate(_border(chroma, band)), axis=0)
    bright = lab[..., 0] > config.plate_min_lightness
    smooth = bright & ~_edges(lab, config)
    edges = np.arange(-100.0, 100.0 + 1e-6, config.plate_colour_radius / 2)
    hist, _, _ = np.histogram2d(chroma[bright][:, 0], chroma[bright][:, 1], bins=(edges, edges))
    hist = ndimage.uniform_filter(hist, size=3, mode="constant")
    centres = (edges[:-1] + edges[1:]) / 2
    best: tuple[float, Plate] | None = None
    min_pixels = config.plate_min_fraction * height * width
    for _ in range(config.plate_candidates):
        peak = np.unravel_index(int(np.argmax(hist)), hist.shape)
        if hist[peak] * 9 < min_pixels / 4:  # too few pixels left to be a plate
            break
        colour = np.array([centres[peak[0]], centres[peak[1]]])
        # a saturated colour spreads more with shading, so its radius grows with its chroma
        radius = config.plate_colour_radius * max(1.0, float(np.hypot(*colour)) / config.plate_radius_chroma)
        hist[np.hypot(centres[:, None] - colour[0], centres[None, :] - colour[1]) < 2 * radius] = 0
        same = bright & (np.linalg.norm(chroma - colour, axis=2) < radius)
        colour = np.median(chroma[same], axis=0)
        same = bright & (np.linalg.norm(chroma - colour, axis=2) < radius)
        neutral = float(np.hypot(*colour)) < config.plate_neutral_chroma
        if not neutral and np.linalg.norm(table - colour) < 2 * config.plate_colour_radius:
            continue  # the table's own colour
        lit = lab[..., 0] > np.median(lab[..., 0][same]) - config.plate_dark_step
        for region in _plate_regions([same, same & smooth, same & lit], min_pixels):
            fitted = _ellipse_of(ndimage.binary_fill_holes(region), config)
            if fitted is None:
                continue
            ellipse, hull, major = fitted
            held = (ndimage.binary_opening(hull & ~region, iterations=2)).sum() / hull.sum()
            least = config.plate_min_food_share if neutral else config.plate_colour_min_food_share
            if not least <= held <= config.plate_max_food_share:
                continue  # nothing on it (a food, a patch of table), or mostly not plate
            if not neutral and ellipse.sum() < config.plate_colour_min_fraction * height * width:
                continue
            # white plates are the common case: a coloured one must be clearly wider to win
            rank = major if neutral else major / config.plate_colour_width_margin
            if best is not None and rank <= best[0]:
                continue
            if _boundary_contrast(lab, region, config) < config.plate_min_contrast:
                continue  # a patch of table in other light, not an object on it
            best = (rank, Plate(colour, radius, float(np.median(lab[..., 0][region])), ellipse, major))
    return None if best is None else best[1]


def plate_in_photo(
    photo_path: str | os.PathLike, config: SegmentConfig = DEFAULT_SEGMENT_CONFIG
) -> tuple[np.ndarray, bool] | None:
    """The plate of a photo file as a full-size bool mask of its fitted ellipse, and whether it is
    white; None if :func:`find_plate` finds none. Found at ``plate_max_side`` pixels, then upsampled."""
    small, full = _load_small(Path(photo_path), replace(config, max_side=config.plate_max_side))
    plate = find_plate(small, config)
    if plate is None:
        return None
    return _upsample(plate.ellipse, full), plate.is_white(config)


def food_seed(photo: np.ndarray, config: SegmentConfig = DEFAULT_SEGMENT_CONFIG) -> np.ndarray:
    """A rough food mask without any prompt: what differs from the plate and the table.

    Inside the plate's ellipse anything not plate-coloured counts; elsewhere a pixel must
    also differ from the colours of all four border bands (table, wall). Of the blobs, the
    one most on the plate wins (so the coin beside it does not); without a plate, the
    largest. Empty if nothing differs.
    """
    return _food_candidates(photo, config)[0]


def _food_candidates(photo: np.ndarray, config: SegmentConfig) -> tuple[np.ndarray, np.ndarray]:
    """(the food seed, every pixel that differs from plate and table); see :func:`food_seed`."""
    import cv2  # deferred: see the imports
    from scipy import ndimage  # deferred: see the imports

    height, width = photo.shape[:2]
    lab = _lab(cv2.GaussianBlur(photo, (0, 0), 1.0))
    weights = np.array([config.lightness_weight, 1.0, 1.0], np.float32)
    table = np.min([np.linalg.norm((lab - side) * weights, axis=2) for side in _side_colours(lab, config)], axis=0)
    candidate = table > config.table_distance
    plate = find_plate(photo, config)
    grow_px = max(1, round(config.plate_zone * max(height, width)))
    if plate is not None:
        inner = ndimage.binary_erosion(plate.ellipse, iterations=grow_px)
        candidate = ~plate.matches(lab, config) & (inner | candidate)
    candidate = ndimage.binary_opening(candidate, iterations=2)
    labels, count = ndimage.label(candidate, structure=np.ones((3, 3), bool))
    if count == 0:
        return candidate, candidate
    # a pixel counts by how clearly it differs from the table (wall patches in other light differ
    # a little); inside the plate, differing from the plate is enough
    weight = np.clip(table / config.table_distance - 1, 0, 1)
    if plate is not None:
        weight[inner] = np.clip(plate.distance(lab) / plate.radius / 2 - 0.5, 0, 1)[inner]
    score = np.bincount(labels.ravel(), weights=weight.ravel(), minlength=count + 1)[1:]
    if plate is not None:
        zone = _support_zone(plate, grow_px, config)
        on_plate = np.bincount(labels[zone], weights=weight[zone], minlength=count + 1)[1:]
        # the food is on the plate: the blob most on it and least off it, unless all on it is
        # small beside a blob off it
        if on_plate.max() >= config.off_plate_ratio * score.max():
            score = 2 * on_plate - score
    return ndimage.binary_fill_holes(labels == int(np.argmax(score)) + 1), candidate


def _support_zone(plate: Plate, grow_px: int, config: SegmentConfig) -> np.ndarray:
    """Where food on the plate can be: its ellipse, grown; for a plate seen from the side (a flat
    ellipse) also a box above its middle."""
    from scipy import ndimage  # deferred: see the imports

    zone = ndimage.binary_dilation(plate.ellipse, iterations=grow_px)
    if plate.seen_from_side:
        rows = np.nonzero(plate.ellipse.any(axis=1))[0]
        cols = np.nonzero(plate.ellipse.any(axis=0))[0]
        width = len(cols)
        top = max(0, int(rows.mean() - config.side_view_height * width))
        left = max(0, int(cols.mean() - config.side_view_reach * width))
        zone[top : int(rows.mean()) + 1, left : int(cols.mean() + config.side_view_reach * width) + 1] = True
    return zone


def prompt_box(
    photo: np.ndarray, config: SegmentConfig = DEFAULT_SEGMENT_CONFIG, seed: np.ndarray | None = None
) -> Box:
    """(x0, y0, x1, y1) around the unprompted food seed, padded, else the centre box (pixels).

    The seed is :func:`food_seed`, else the largest blob far from the median border colour.
    """
    height, width = photo.shape[:2]
    band = max(1, round(config.border_width * min(height, width)))
    seed = food_seed(photo, config) if seed is None else seed
    if not config.min_foreground_fraction <= seed.mean() <= config.max_foreground_fraction:
        seed = _salient_blob(photo, config)  # nothing stood out from plate and table: the old cue
    if config.min_foreground_fraction <= seed.mean() <= config.max_foreground_fraction:
        ys, xs = np.nonzero(seed)
        pad_x = config.salient_box_padding * (xs.max() - xs.min() + 1)
        pad_y = config.salient_box_padding * (ys.max() - ys.min() + 1)
        x0, x1 = max(band, int(xs.min() - pad_x)), min(width - band - 1, int(xs.max() + pad_x))
        y0, y1 = max(band, int(ys.min() - pad_y)), min(height - band - 1, int(ys.max() + pad_y))
        if x1 > x0 and y1 > y0:
            return x0, y0, x1, y1
    margin_x, margin_y = int(config.centre_box_margin * width), int(config.centre_box_margin * height)
    return margin_x, margin_y, width - margin_x - 1, height - margin_y - 1


def _grabcut(photo: np.ndarray, labels: np.ndarray, photo_path: Path, config: SegmentConfig) -> np.ndarray:
    """GrabCut from initial labels (cv2.GC_*); the largest filled foreground blob."""
    import cv2  # deferred: see the imports

    background_model = np.zeros((1, 65), np.float64)
    foreground_model = np.zeros((1, 65), np.float64)
    cv2.setRNGSeed(config.seed)  # GrabCut's k-means draws from OpenCV's global RNG
    bgr = cv2.cvtColor(photo, cv2.COLOR_RGB2BGR)
    try:
        cv2.grabCut(
            bgr, labels, None, background_model, foreground_model, config.grabcut_iterations, cv2.GC_INIT_WITH_MASK
        )
    except cv2.error as exc:
        raise InputError(f"GrabCut failed on photo {photo_path}: {exc}", path=photo_path) from exc
    return largest_component_filled((labels == cv2.GC_FGD) | (labels == cv2.GC_PR_FGD))


def _segment_grabcut(
    photo_path: Path, mask_path: Path | None, box: Box | None, config: SegmentConfig, extra: dict
) -> np.ndarray:
    import cv2  # deferred: see the imports

    photo, full = _load_small(photo_path, config)
    height, width = photo.shape[:2]
    labels = np.full((height, width), cv2.GC_BGD, np.uint8)
    if box is not None:
        # the ECUSTFD paper's set-up: outside the box is sure background, inside probable food
        x0, y0, x1, y1 = _small_box(box, full, (height, width), photo_path)
        labels[y0 : y1 + 1, x0 : x1 + 1] = cv2.GC_PR_FGD
        if (labels == cv2.GC_BGD).sum() == 0:  # a box over the whole photo leaves the border as background
            band = max(1, round(config.border_width * min(height, width)))
            labels[:band], labels[-band:], labels[:, :band], labels[:, -band:] = (cv2.GC_BGD,) * 4
        mask = _grabcut(photo, labels, photo_path, config)
        if not mask.any():
            raise InputError(f"GrabCut found no food inside the food box {box} of photo {photo_path}", path=photo_path)
        return _upsample(mask, full)
    seed, candidate = _food_candidates(photo, config)
    x0, y0, x1, y1 = prompt_box(photo, config, seed)
    labels[y0 : y1 + 1, x0 : x1 + 1] = cv2.GC_PR_FGD
    if seed.any():
        # in the box, plate and table start as background, so GrabCut does not take the plate
        inside = labels == cv2.GC_PR_FGD
        labels[inside & ~(seed | candidate)] = cv2.GC_PR_BGD
    mask = _grabcut(photo, labels, photo_path, config)
    if mask.mean() < config.min_foreground_fraction and seed.any():
        mask = seed  # GrabCut lost a faint food; the seed is still a mask
    return _upsample(mask, full)


def _segment_sam(
    photo_path: Path, mask_path: Path | None, box: Box | None, config: SegmentConfig, extra: dict
) -> np.ndarray:
    checkpoint = extra.get("checkpoint")
    try:
        from segment_anything import SamPredictor, sam_model_registry
    except ImportError as exc:
        raise RuntimeError(
            "segmenter 'sam' needs the segment_anything package: "
            "pip install 'git+https://github.com/facebookresearch/segment-anything.git' "
            "(or pip install segment-anything), then set params.checkpoint to a local "
            "sam_vit_b_01ec64.pth / sam_vit_l_0b3195.pth / sam_vit_h_4b8939.pth file"
        ) from exc
    if not checkpoint:
        raise ConfigError(
            "segmenter 'sam' needs params.checkpoint: the path of a local SAM checkpoint "
            "(e.g. sam_vit_b_01ec64.pth) matching params.sam_model_type"
        )
    checkpoint = Path(checkpoint)
    if not checkpoint.is_file():
        raise InputError(
            f"SAM checkpoint {checkpoint} not found; download it once from the segment-anything "
            "release page and point params.checkpoint at it",
            path=checkpoint,
        )
    if config.sam_model_type not in sam_model_registry:
        raise ConfigError(f"sam_model_type {config.sam_model_type!r} not in {sorted(sam_model_registry)}")
    photo, full = _load_small(photo_path, config)
    prompt = prompt_box(photo, config) if box is None else _small_box(box, full, photo.shape[:2], photo_path)
    model = sam_model_registry[config.sam_model_type](checkpoint=str(checkpoint)).to(config.sam_device)
    predictor = SamPredictor(model)
    predictor.set_image(photo)
    masks, scores, _ = predictor.predict(box=np.asarray(prompt, float), multimask_output=True)
    best = np.asarray(masks[int(np.argmax(scores))], bool)
    return _upsample(largest_component_filled(best), full)


_SEGMENTERS: dict[str, Segmenter] = {
    "provided": _segment_provided,
    "alpha": _segment_alpha,
    "grabcut": _segment_grabcut,
    "sam": _segment_sam,
}


def available_segmenters() -> list[str]:
    """Names accepted by :func:`segment`."""
    return sorted(_SEGMENTERS)


def segment(
    name: str,
    photo_path: str | os.PathLike,
    *,
    provided_mask: str | os.PathLike | None = None,
    params: dict[str, Any] | None = None,
    box: Box | None = None,
) -> np.ndarray:
    """Foreground mask (bool, H x W at the photo's size) of ``photo_path`` by segmenter ``name``.

    ``params`` may override any :class:`SegmentConfig` field and carry backend extras
    (``checkpoint`` for ``sam``). ``box`` is the food box (x0, y0, x1, y1) in photo pixels:
    the prompt of ``grabcut`` and ``sam``; the other segmenters ignore it.
    """
    if name not in _SEGMENTERS:
        raise ConfigError(f"unknown segmenter {name!r}; available: {available_segmenters()}")
    config, extra = _config_from(params)
    photo_path = Path(photo_path)
    mask_path = None if provided_mask is None else Path(provided_mask)
    mask = _SEGMENTERS[name](photo_path, mask_path, box, config, extra)
    source = mask_path if (name == "provided" and mask_path is not None) else photo_path
    try:
        return validate_mask(mask, source, config)
    except InputError as exc:
        if box is None or name not in ("grabcut", "sam"):
            raise
        raise InputError(f"{exc.message} (segmenter {name!r} prompted by the food box {box})", path=exc.path) from exc


def segment_to_file(
    name: str,
    photo_path: str | os.PathLike,
    out_mask: str | os.PathLike,
    *,
    provided_mask: str | os.PathLike | None = None,
    params: dict[str, Any] | None = None,
    item: str | None = None,
    frame: str | None = None,
    box: Box | None = None,
) -> dict[str, Any]:
    """Segment and save the mask PNG; return {foreground_fraction, height, width}. Errors name item/frame."""
    try:
        mask = segment(name, photo_path, provided_mask=provided_mask, params=params, box=box)
    except InputError as exc:
        raise exc.for_item(item, frame) from exc
    save_mask(mask, out_mask)
    return {"foreground_fraction": float(mask.mean()), "height": mask.shape[0], "width": mask.shape[1]}


# --------------------------------------------------------------------------- per-item jobs


def segment_frames(
    method: str,
    item_id: str,
    frame_ids: Sequence[str],
    photo_paths: Sequence[str],
    provided_mask_paths: Sequence[str],
    out_paths: Sequence[str],
    params: Mapping,
    log: Log = print,
    boxes: Sequence[tuple[int, int, int, int] | None] | None = None,
) -> None:
    """Write the food mask of every frame of one item; errors name the item, frame and file.

    ``boxes``: a food box per frame (photo pixels) or None; grabcut and sam take it as their prompt.
    """
    extra = {"checkpoint": params["sam_checkpoint"]} if params.get("sam_checkpoint") else {}
    boxes = list(boxes) if boxes is not None else [None] * len(frame_ids)
    for frame, photo, provided, out, box in zip(frame_ids, photo_paths, provided_mask_paths, out_paths, boxes, strict=True):
        prompt = box if method in ("grabcut", "sam") else None
        stats = segment_to_file(
            method,
            photo,
            out,
            provided_mask=provided if method == "provided" else None,
            params=extra,
            item=item_id,
            frame=frame,
            box=prompt,
        )
        how = f" (prompted by the food box {prompt})" if prompt else ""
        log(f"{item_id}/{frame}: mask covers {100 * stats['foreground_fraction']:.1f}% of the photo{how}")


def frame_boxes(meta_path: str | None, frame_ids: Sequence[str]) -> list[tuple[int, int, int, int] | None]:
    """Each frame's food box from an item's meta.json (None where the dataset gives none)."""
    if not meta_path:
        return [None] * len(frame_ids)
    by_frame = {f["frame_id"]: f for f in read_json(meta_path).get("frames", [])}
    return [parse_box(str(by_frame.get(frame, {}).get("food_box") or "")) for frame in frame_ids]


def boxes_from_file(box_path: str | None, original_size: Sequence[int], photo_size: Sequence[int]) -> list:
    """A user's food boxes ``<name>.box.txt``, one food per line ("x0,y0,x1,y1" in the original
    photo's pixels), in the prepared photo's pixels (which may be downscaled); [] without a file."""
    if not box_path:
        return []
    boxes = []
    for number, line in enumerate(Path(box_path).read_text().splitlines(), start=1):
        if not line.strip():
            continue
        try:
            boxes.append(scaled_box(parse_box(line.strip()), original_size, photo_size))
        except (InputError, ValueError) as exc:
            raise InputError(f"box file {box_path}, line {number}: {exc}", path=box_path) from None
    if not boxes:
        raise InputError(f"box file {box_path} is empty; write x0,y0,x1,y1 in pixels of the photo, one food per line", path=box_path)
    return boxes

