"""Reference objects of known size (coins, cards, plates): what turns pixels into metres.

``config/reference_objects.csv`` has one row per object: its name, kind, shape and the size
of the measure that its image box gives (a disc's diameter, a card's long side). A frame
names the object it shows and its box; :func:`metres_per_pixel` is then the scale at the
object (an approximation elsewhere in the photo, which the per-category corrections absorb).

A plate's apparent diameter is the major axis of an ellipse fitted to its mask
(:func:`plate_ellipse_axes_px`), which food on the plate or a cropped rim does not shrink.
:func:`geom_cues` turns a photo's masks and reference boxes into the scale cues that
``pairwise_geom``, ``pairwise_prior`` and ``pairwise_ref`` see.
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import ConfigError, InputError
from .io import cell_text, load_image
from .segment.boxes import parse_box
from .segment.ellipse import fit_outline_ellipse

SHAPES = ("disc", "rectangle")
#: A bank card's long side over its short side (ISO/IEC 7810 ID-1: 85.60 x 53.98 mm).
CARD_ASPECT = 85.60 / 53.98
Box = tuple[int, int, int, int]


@dataclass(frozen=True)
class ReferenceObject:
    name: str
    kind: str  # coin, card, plate, cutlery
    shape: str  # disc or rectangle
    size_m: float  # the measure the box gives: a disc's diameter, a rectangle's long side
    source: str


def load_references(path: str | os.PathLike) -> dict[str, ReferenceObject]:
    """The table of known objects, keyed by name; errors name the file, the row and the column."""
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: reference-object table not found")
    with open(path, newline="", encoding="utf-8") as handle:
        rows = list(csv.DictReader(handle))
    table: dict[str, ReferenceObject] = {}
    for line, row in enumerate(rows, start=2):
        name = (row.get("name") or "").strip()
        try:
            size = float(row.get("size_m") or "nan")
        except ValueError:
            size = float("nan")
        shape = (row.get("shape") or "").strip()
        if not name or name in table:
            raise ConfigError(f"{path}: line {line}, column 'name': empty or duplicate name {name!r}")
        if not (math.isfinite(size) and 0 < size < 2):
            raise ConfigError(f"{path}: {name!r}, column 'size_m': a size in metres is needed, got {row.get('size_m')!r}")
        if shape not in SHAPES:
            raise ConfigError(f"{path}: {name!r}, column 'shape': {shape!r} is not one of {SHAPES}")
        if not (row.get("source") or "").strip():
            raise ConfigError(f"{path}: {name!r}, column 'source': every size needs its source")
        table[name] = ReferenceObject(name, (row.get("kind") or "").strip(), shape, size, row["source"].strip())
    return table


def box_measure_px(box: Box, shape: str) -> float:
    """The box's pixel length of the object's measure.

    A disc seen at a slant is an ellipse whose major axis, the longer box side, stays the
    true diameter; a rectangle's long side is taken as the longer box side (exact only when
    it lies square to the image).
    """
    x0, y0, x1, y1 = box
    return float(max(x1 - x0, y1 - y0))


def metres_per_pixel(reference: ReferenceObject, box: Box, where: str = "") -> float:
    """Metres per pixel at the reference object from its box in the photo."""
    pixels = box_measure_px(box, reference.shape)
    if not pixels > 0:
        raise InputError(f"the {reference.name} box {box} has no size{f' in {where}' if where else ''}", path=where or None)
    return reference.size_m / pixels


# --------------------------------------------------------------------------- a plate's ellipse


MASK_THRESHOLD = 127  # grey level above which a mask pixel is "on"


def binary_mask(mask: np.ndarray) -> np.ndarray:
    """A mask image (bool, 0/1 or 0/255, grey or colour) as uint8 0/1."""
    mask = np.asarray(mask)
    if mask.ndim == 3:
        mask = mask.max(axis=2)
    if mask.dtype == bool:
        return mask.astype(np.uint8)
    threshold = 0.5 if mask.max(initial=0) <= 1 else MASK_THRESHOLD
    return (mask > threshold).astype(np.uint8)


def plate_ellipse_axes_px(plate_mask: np.ndarray) -> tuple[float, float]:
    """(major, minor) full axis lengths in pixels of the ellipse fitted to the plate's rim
    (:func:`~realscale.segment.ellipse.fit_outline_ellipse` with ``rim=True``)."""
    binary = binary_mask(plate_mask)
    if not binary.any():
        raise InputError("plate mask is empty")
    fitted = fit_outline_ellipse(binary, rim=True)
    major = minor = 0.0
    if fitted is not None:
        _, (_, (axis_a, axis_b), _) = fitted
        major, minor = max(axis_a, axis_b), min(axis_a, axis_b)
    if not (np.isfinite(major) and major > 0):
        raise InputError("plate mask is too small to fit an ellipse")
    # Contour points sit on the centres of the boundary pixels, half a pixel inside the edge.
    return float(major + 1.0), float(minor + 1.0)


def fit_ellipse_major_axis_px(plate_mask: np.ndarray) -> float:
    """Apparent major axis (full length, pixels) of the plate: ellipse fit to the convex hull of
    the largest outer contour, so food covering the centre or the rim does not shrink it."""
    return plate_ellipse_axes_px(plate_mask)[0]


# --------------------------------------------------------------------------- scale cues of a photo (pairwise_geom)


GEOM_CUE_NAMES: tuple[str, ...] = (
    "food_area_frac",  # food pixels / image pixels
    "food_bbox_w_frac",  # food bounding-box width / image width
    "food_bbox_h_frac",  # food bounding-box height / image height
    "food_sqrt_area_frac",  # sqrt(food pixels) / image max side: a linear size in image units
    "has_plate",  # 1 when a plate mask was given and non-empty, else 0 (plate cues are then 0)
    "plate_major_frac",  # plate ellipse major axis / image max side
    "plate_minor_to_major",  # plate ellipse minor / major axis: cos of the camera's tilt to the plate
    "food_to_plate_area",  # food pixels / plate ellipse area (pi/4 * major * minor)
    "food_sqrt_area_to_plate_major",  # sqrt(food pixels) / plate major: food size in plate diameters
    "food_bbox_to_plate_major",  # max(food bbox side) / plate major axis
    "has_ref",  # 1 when the photo shows a reference object of known size (a coin), else 0
    "ref_major_frac",  # the reference's box measure / image max side
    "food_sqrt_area_m",  # sqrt(food pixels) in metres at the reference's scale
    "food_bbox_m",  # max(food bbox side) in metres at the reference's scale
    "log_food_area_m2",  # log of the food's area in m^2 (V ~ A^1.5 is linear in it)
    "has_known_plate",  # 1 when the plate is a known object of recorded size (ECUSTFD's two plates), else 0
    "food_sqrt_area_m_plate",  # sqrt(food pixels) in metres at the known plate's scale
    "log_food_area_m2_plate",  # log of the food's area in m^2 at the known plate's scale
)


def geom_cues(
    mask_path: str | os.PathLike,
    plate_mask_path: str | os.PathLike | None = None,
    ref_box: str | None = None,
    ref_size_m: float | None = None,
    plate_size_m: float | None = None,
) -> np.ndarray:
    """Explicit scale cues of one photo, float32 of shape (len(GEOM_CUE_NAMES),), in GEOM_CUE_NAMES order.

    ``ref_box`` ("x0,y0,x1,y1") and ``ref_size_m``: a reference object of known size in the photo.
    ``plate_size_m``: the plate's diameter where it is a known object (never a rendered plate's
    true size, which a photo does not tell).
    """
    food = binary_mask(load_image(mask_path, mode="L"))
    height, width = food.shape
    max_side = float(max(height, width))
    area = float(food.sum())
    if area == 0:
        raise InputError(f"food mask {mask_path} is empty", path=mask_path)
    rows, cols = np.nonzero(food)
    bbox_w = float(cols.max() - cols.min() + 1)
    bbox_h = float(rows.max() - rows.min() + 1)
    cues = dict.fromkeys(GEOM_CUE_NAMES, 0.0)
    cues.update(
        food_area_frac=area / (height * width),
        food_bbox_w_frac=bbox_w / width,
        food_bbox_h_frac=bbox_h / height,
        food_sqrt_area_frac=math.sqrt(area) / max_side,
    )
    bbox_side = max(bbox_w, bbox_h)
    plate_path = cell_text(plate_mask_path) or None
    if plate_path is not None:
        cues.update(_plate_cues(plate_path, mask_path, food.shape, area, bbox_side, max_side, plate_size_m))
    cues.update(_ref_cues(ref_box, ref_size_m, area, bbox_side, max_side))
    return np.asarray([cues[name] for name in GEOM_CUE_NAMES], dtype=np.float32)


def _plate_cues(
    plate_path: str,
    mask_path: str | os.PathLike,
    food_shape: tuple[int, int],
    area: float,
    bbox_side: float,
    max_side: float,
    plate_size_m: float | None,
) -> dict[str, float]:
    """The plate cues of :func:`geom_cues` (none where the plate mask is empty).

    ``area`` and ``bbox_side`` (the box's longer side) measure the food in pixels, ``max_side``
    the image.
    """
    height, width = food_shape
    plate = load_image(plate_path, mode="L")
    if plate.shape != food_shape:
        raise InputError(
            f"plate mask {plate_path} is {plate.shape[1]}x{plate.shape[0]} but food mask {mask_path} "
            f"is {width}x{height}",
            path=plate_path,
        )
    if not binary_mask(plate).any():
        return {}
    try:
        major, minor = plate_ellipse_axes_px(plate)
    except InputError as exc:
        raise InputError(f"{exc.message} in {plate_path}", path=plate_path) from exc
    cues = dict(
        has_plate=1.0,
        plate_major_frac=major / max_side,
        plate_minor_to_major=minor / major,
        food_to_plate_area=area / (math.pi / 4.0 * major * minor),
        food_sqrt_area_to_plate_major=math.sqrt(area) / major,
        food_bbox_to_plate_major=bbox_side / major,
    )
    plate_size = float("nan") if plate_size_m is None else float(plate_size_m)
    if math.isfinite(plate_size) and plate_size > 0:
        m_per_px = plate_size / major
        cues.update(
            has_known_plate=1.0,
            food_sqrt_area_m_plate=math.sqrt(area) * m_per_px,
            log_food_area_m2_plate=math.log(area * m_per_px**2),
        )
    return cues


def _ref_cues(
    ref_box: str | None, ref_size_m: float | None, area: float, bbox_side: float, max_side: float
) -> dict[str, float]:
    """The reference-object cues of :func:`geom_cues` (none without a box and a size)."""
    box = parse_box(cell_text(ref_box))
    size = float("nan") if ref_size_m is None else float(ref_size_m)
    if not (box is not None and math.isfinite(size) and size > 0):
        return {}
    m_per_px = size / box_measure_px(box, "disc")
    return dict(
        has_ref=1.0,
        ref_major_frac=box_measure_px(box, "disc") / max_side,
        food_sqrt_area_m=math.sqrt(area) * m_per_px,
        food_bbox_m=bbox_side * m_per_px,
        log_food_area_m2=math.log(area * m_per_px**2),
    )
