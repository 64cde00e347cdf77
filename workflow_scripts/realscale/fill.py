"""coin_fill: a food's volume from its top and side photos, each scaled by its coin.

V = c · k(category) · A_top · H_side: the food's coin-scaled area seen from above, times its
height seen from the side, times the share of that prism its shape fills. k is measured on the
category's synthfood meshes (:func:`shape_fill`; an ellipsoid fills 2/3 of it at any size and
aspect, a box all of it), so it needs no training photo. c, the photo factor, is what photos
add to the meshes' geometry (perspective, a side view from above the table, the mask's edge): the
median over the training items with both views of V / (k · A_top · H_side), per category where
enough training items have it, else over all of them.

Where coin_two_view's ridge learns seven weights from the training items, coin_fill fits one
number per category at most, so a few synthfood items are enough to carry it to real photos.
"""

from __future__ import annotations

import functools
import math
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, field, replace
from typing import ClassVar

import numpy as np
import pandas as pd
from PIL import Image, ImageDraw

from .foods import FoodSpec
from .units import ML_PER_CUBIC_METRE

#: An ellipsoid's volume over its footprint's area times its height, at any size and aspect: the
#: fill factor of a category with no generator.
ELLIPSOID_FILL = 2.0 / 3.0
#: Meshes per category whose fill factors are averaged (geometric mean).
FILL_SEEDS = 5
#: Pixels across the footprint's longest side when it is rasterized.
FOOTPRINT_PIXELS = 400
#: Training items of a category, with both views and a coin, that give it a photo factor of its own.
MIN_CATEGORY_ITEMS = 3


def footprint_area_m2(vertices: np.ndarray, faces: np.ndarray, pixels: int = FOOTPRINT_PIXELS) -> float:
    """The area (m²) of a mesh's shadow straight down: its triangles projected on the table."""
    xy = np.asarray(vertices, dtype=float)[:, :2]
    low = xy.min(axis=0)
    per_m = (pixels - 1) / max(float((xy.max(axis=0) - low).max()), 1e-12)
    image = Image.new("L", (pixels, pixels))
    draw = ImageDraw.Draw(image)
    for triangle in (xy[np.asarray(faces)] - low) * per_m:
        draw.polygon([tuple(point) for point in triangle], fill=255)
    return float((np.asarray(image) > 0).sum()) / per_m**2


@functools.lru_cache(maxsize=None)
def shape_fill(spec: FoodSpec, seeds: int = FILL_SEEDS) -> float:
    """The share of the prism (footprint × height) that the category's whole items fill: the
    geometric mean over ``seeds`` seeded synthfood meshes; ELLIPSOID_FILL without a generator."""
    if not spec.generator:
        return ELLIPSOID_FILL
    # Imported here: the shapes bring trimesh, which the rest of the baselines never need.
    from .synthfood.shapes import DEFAULT_SHAPE_CONFIG, make_food_mesh

    whole = replace(DEFAULT_SHAPE_CONFIG, bite_probability=0.0)
    logs = []
    for seed in range(seeds):
        mesh = make_food_mesh(spec, np.random.default_rng(seed), config=whole).mesh
        logs.append(math.log(mesh.volume / (footprint_area_m2(mesh.vertices, mesh.faces) * float(mesh.extents[2]))))
    return float(math.exp(np.mean(logs)))


def fill_factors(foods: Mapping[str, FoodSpec], categories: Sequence[str]) -> dict[str, float]:
    """shape_fill of each of ``categories`` (ELLIPSOID_FILL for one the foods table lacks),
    measured once per generator: its shape does not depend on the category's size range."""
    by_generator: dict[str, float] = {}
    fills = {}
    for category in sorted(set(categories)):
        spec = foods.get(category)
        if spec is None or not spec.generator:
            fills[category] = ELLIPSOID_FILL
            continue
        if spec.generator not in by_generator:
            by_generator[spec.generator] = shape_fill(spec)
        fills[category] = by_generator[spec.generator]
    return fills


def prism_ml(table: pd.DataFrame) -> np.ndarray:
    """Per row of an :func:`extents.view_means` table: the top's area times the side's height, in mL."""
    log_area = 2.0 * table[("log_sqrt_area_m", "top")].to_numpy(dtype=float)
    return np.exp(log_area + table[("log_box_h_m", "side")].to_numpy(dtype=float)) * ML_PER_CUBIC_METRE


@dataclass(frozen=True)
class FillFit:
    """coin_fill's factors: the shape's fill per category, and the photo factor (global, and per
    category where MIN_CATEGORY_ITEMS training items give one)."""

    METHOD: ClassVar[str] = "coin_fill"
    fills: dict[str, float]
    photo_factor: float
    by_category: dict[str, float] = field(default_factory=dict)
    items: int = 0

    def predict(self, table: pd.DataFrame, categories: Sequence[str]) -> np.ndarray:
        """Volumes (mL) of the items of ``table`` (one row each, both views), of ``categories``."""
        factors = [self.fills.get(c, ELLIPSOID_FILL) * self.by_category.get(c, self.photo_factor) for c in categories]
        return prism_ml(table) * np.asarray(factors, dtype=float)

    def to_dict(self) -> dict:
        return {"method": self.METHOD, "fills": self.fills, "photo_factor": self.photo_factor,
                "by_category": self.by_category, "training_items": self.items}

    @classmethod
    def from_dict(cls, data: Mapping) -> "FillFit":
        return cls(dict(data["fills"]), float(data["photo_factor"]), dict(data.get("by_category", {})), int(data["training_items"]))


def fit_fill(table: pd.DataFrame, categories: Sequence[str], volumes_ml: Sequence[float], fills: Mapping[str, float],
             min_category_items: int = MIN_CATEGORY_ITEMS) -> FillFit:
    """coin_fill's photo factors from training items (``table``: one :func:`extents.view_means`
    row each, with both views): the median of log(V / (k · A_top · H_side)), over all of them and
    per category with at least ``min_category_items``. No item: a photo factor of 1 (the meshes alone)."""
    categories = np.asarray(categories, dtype=str)
    fills = dict(fills)
    if len(table) == 0:
        return FillFit(fills, 1.0)
    shape = np.asarray([fills.get(c, ELLIPSOID_FILL) for c in categories])
    residual = pd.Series(np.log(np.asarray(volumes_ml, dtype=float) / (prism_ml(table) * shape)), index=categories)
    grouped = residual.groupby(level=0)
    by_category = {c: float(math.exp(r.median())) for c, r in grouped if len(r) >= min_category_items}
    return FillFit(fills, float(math.exp(residual.median())), by_category, len(table))
