"""GrabCut: from the food box, or else from the food that differs from the plate and the table."""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Sequence

import cv2
import numpy as np
from scipy import ndimage

from ..errors import InputError
from .boxes import Box
from .config import DEFAULT_SEGMENT_CONFIG, SegmentConfig
from .image import border_band, border_bands, largest_component_filled, load_small, small_box, to_lab, upsample
from .plates import Plate, PlateCandidate, plate_candidates, widest_plate

#: Picks the plate among a photo's candidates (None: no plate): the widest by default, or a
#: run's plate scorer (:meth:`realscale.find.plates.PlateScorer.choose`).
PlateChoice = Callable[[Sequence[PlateCandidate]], "Plate | None"]


def food_seed(photo: np.ndarray, config: SegmentConfig = DEFAULT_SEGMENT_CONFIG) -> np.ndarray:
    """A rough food mask without any prompt: what differs from the plate and the table.

    Inside the plate's ellipse anything not plate-coloured counts; elsewhere a pixel must
    also differ from the colours of all four border bands (table, wall). Of the blobs, the
    one most on the plate wins (so the coin beside it does not); without a plate, the
    largest. Empty if nothing differs.
    """
    return _food_candidates(photo, config)[0]


def _food_candidates(photo: np.ndarray, config: SegmentConfig, choose_plate: PlateChoice = widest_plate) -> tuple[np.ndarray, np.ndarray]:
    """(the food seed, every pixel that differs from plate and table); see :func:`food_seed`.
    ``choose_plate`` picks the plate among the photo's candidates."""
    height, width = photo.shape[:2]
    lab = to_lab(cv2.GaussianBlur(photo, (0, 0), 1.0))
    weights = np.array([config.lightness_weight, 1.0, 1.0], np.float32)
    table = np.min([np.linalg.norm((lab - side) * weights, axis=2) for side in _side_colours(lab, config)], axis=0)
    candidate = table > config.table_distance
    plate = choose_plate(plate_candidates(photo, config))
    grow_px = max(1, round(config.plate_zone * max(height, width)))
    if plate is not None:
        inner = ndimage.binary_erosion(plate.ellipse, iterations=grow_px)
        candidate = ~plate.matches(lab, config) & (inner | candidate)
        if not plate.seen_from_side:  # from the side the food's shadow falls behind it, and dark food is shadow-like
            candidate &= ~plate.shadow(lab, config)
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


def _side_colours(lab: np.ndarray, config: SegmentConfig) -> np.ndarray:
    """Median Lab colour of each of the four border bands (the table, or the wall behind)."""
    return np.array([np.median(side, axis=0) for side in border_bands(lab, border_band(lab.shape, config))])


def _support_zone(plate: Plate, grow_px: int, config: SegmentConfig) -> np.ndarray:
    """Where food on the plate can be: its ellipse, grown; for a plate seen from the side (a flat
    ellipse) also a box above its middle."""
    zone = ndimage.binary_dilation(plate.ellipse, iterations=grow_px)
    if plate.seen_from_side:
        rows = np.nonzero(plate.ellipse.any(axis=1))[0]
        cols = np.nonzero(plate.ellipse.any(axis=0))[0]
        width = len(cols)
        top = max(0, int(rows.mean() - config.side_view_height * width))
        left = max(0, int(cols.mean() - config.side_view_reach * width))
        zone[top : int(rows.mean()) + 1, left : int(cols.mean() + config.side_view_reach * width) + 1] = True
    return zone


def _salient_blob(photo: np.ndarray, config: SegmentConfig) -> np.ndarray:
    """Largest blob whose colour is far from the median border colour (Otsu threshold)."""
    height, width = photo.shape[:2]
    lab = cv2.cvtColor(photo, cv2.COLOR_RGB2LAB).astype(np.float32)
    band = border_band(photo.shape, config)
    distance = np.linalg.norm(lab - np.median(np.concatenate(border_bands(lab, band)), axis=0), axis=2)
    distance = cv2.GaussianBlur(distance, (0, 0), sigmaX=max(1.0, 0.01 * max(height, width)))
    scaled = np.clip(distance / max(float(distance.max()), 1e-6) * 255, 0, 255).astype(np.uint8)
    _, salient = cv2.threshold(scaled, 0, 1, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    return largest_component_filled(salient.astype(bool))


def prompt_box(
    photo: np.ndarray, config: SegmentConfig = DEFAULT_SEGMENT_CONFIG, seed: np.ndarray | None = None
) -> Box:
    """(x0, y0, x1, y1) around the unprompted food seed, padded, else the centre box (pixels).

    The seed is :func:`food_seed`, else the largest blob far from the median border colour.
    """
    height, width = photo.shape[:2]
    band = border_band(photo.shape, config)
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


def segment_grabcut(photo_path: Path, box: Box | None, config: SegmentConfig,
                    choose_plate: PlateChoice | None = None) -> np.ndarray:
    """The food mask at the photo's size, from the food box (photo pixels) or, without one, from
    :func:`food_seed`, on the plate that ``choose_plate`` picks (the widest by default)."""
    photo, full = load_small(photo_path, config)
    height, width = photo.shape[:2]
    labels = np.full((height, width), cv2.GC_BGD, np.uint8)
    if box is not None:
        # the ECUSTFD paper's set-up: outside the box is sure background, inside probable food
        x0, y0, x1, y1 = small_box(box, full, (height, width), photo_path)
        labels[y0 : y1 + 1, x0 : x1 + 1] = cv2.GC_PR_FGD
        if (labels == cv2.GC_BGD).sum() == 0:  # a box over the whole photo leaves the border as background
            band = border_band(photo.shape, config)
            labels[:band], labels[-band:], labels[:, :band], labels[:, -band:] = (cv2.GC_BGD,) * 4
        mask = _grabcut(photo, labels, photo_path, config)
        if not mask.any():
            raise InputError(f"GrabCut found no food inside the food box {box} of photo {photo_path}", path=photo_path)
        return upsample(mask, full)
    seed, candidate = _food_candidates(photo, config, choose_plate or widest_plate)
    x0, y0, x1, y1 = prompt_box(photo, config, seed)
    labels[y0 : y1 + 1, x0 : x1 + 1] = cv2.GC_PR_FGD
    if seed.any():
        # in the box, plate and table start as background, so GrabCut does not take the plate
        inside = labels == cv2.GC_PR_FGD
        labels[inside & ~(seed | candidate)] = cv2.GC_PR_BGD
    mask = _grabcut(photo, labels, photo_path, config)
    if mask.mean() < config.min_foreground_fraction and seed.any():
        mask = seed  # GrabCut lost a faint food; the seed is still a mask
    return upsample(mask, full)
