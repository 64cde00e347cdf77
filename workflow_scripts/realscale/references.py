"""Reference objects of known size (coins, cards, plates): what turns pixels into metres.

``config/reference_objects.csv`` has one row per object: its name, kind, shape and the size
of the measure that its image box gives (a disc's diameter, a card's long side). A frame
names the object it shows and its box; :func:`metres_per_pixel` is then the scale at the
object (an approximation elsewhere in the photo, which the per-category corrections absorb).
"""

from __future__ import annotations

import csv
import math
import os
from dataclasses import dataclass
from pathlib import Path

from .errors import ConfigError, InputError

SHAPES = ("disc", "rectangle")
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
