"""The food table: per-category real-world size ranges, density and energy density.

One row of ``config/foods.csv`` per category. Sizes are in metres, or in mL when
``size_dim`` is ``volume``; density is g/mL and energy density kcal/g, so that
volume (mL) -> mass (g) -> energy (kcal).
"""

from __future__ import annotations

import csv
import dataclasses
import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .errors import ConfigError

#: What ``size`` means for a category; see :func:`realscale.synthfood.shapes.measure_size`.
#: diameter: widest horizontal extent (m); length: longest extent (m); volume: mL.
SIZE_DIMS = ("diameter", "length", "volume")

#: The values of the ``generator`` column: the shapes :mod:`realscale.synthfood.shapes` makes.
#: Listed here so that reading the table does not import trimesh; shapes registers exactly these.
GENERATORS = (
    "apple", "bagel", "banana", "bread_slice", "cake_slice", "cheese", "cookie", "egg",
    "fried_dough_twist", "grape", "lemon", "muffin", "orange", "potato", "rice_mound", "sushi_roll",
)

_TRUE_WORDS = {"true", "yes", "1"}
_FALSE_WORDS = {"false", "no", "0"}


@dataclass(frozen=True)
class FoodSpec:
    """One category of the food table (sizes in metres, or mL when ``size_dim`` is volume)."""

    category: str
    generator: str
    size_dim: str
    size_min: float
    size_max: float
    portion: bool
    fndds_code: str
    fndds_description: str
    density_g_per_ml: float
    kcal_per_g: float
    size_source: str
    nutrition_source: str

    def mass_g(self, volume_ml: float) -> float:
        """Mass in grams of ``volume_ml`` millilitres of this food."""
        return float(volume_ml) * self.density_g_per_ml

    def energy_kcal(self, volume_ml: float) -> float:
        """Energy in kcal of ``volume_ml`` millilitres of this food."""
        return self.mass_g(volume_ml) * self.kcal_per_g


COLUMNS: tuple[str, ...] = tuple(field.name for field in dataclasses.fields(FoodSpec))
_POSITIVE_COLUMNS = ("size_min", "size_max", "density_g_per_ml", "kcal_per_g")
_TEXT_COLUMNS = ("fndds_description", "size_source", "nutrition_source")
# Rows with no generator are foods synthfood does not make (real datasets' categories): they
# still give energy and a typical portion. Their FNDDS code may be empty where none exists.
_OPTIONAL_TEXT_COLUMNS = ("generator", "fndds_code")


def load_foods(path: str | os.PathLike) -> dict[str, FoodSpec]:
    """Read and validate the food table; return specs keyed by category.

    Raises ConfigError naming the file, the category and the column at fault.
    """
    path = Path(path)
    if not path.is_file():
        raise ConfigError(f"{path}: food table not found")
    with open(path, newline="", encoding="utf-8") as handle:
        reader = csv.DictReader(handle)
        header = [name.strip() for name in (reader.fieldnames or [])]
        _check_header(path, header)
        rows = [
            {key.strip(): (value or "").strip() for key, value in row.items() if key is not None}
            for row in reader
        ]
    if not rows:
        raise ConfigError(f"{path}: food table has no rows")
    foods: dict[str, FoodSpec] = {}
    for line_number, row in enumerate(rows, start=2):
        spec = _parse_row(path, line_number, row)
        if spec.category in foods:
            raise ConfigError(
                f"{path}: category {spec.category!r}, column 'category': duplicate category (line {line_number})"
            )
        foods[spec.category] = spec
    return foods


def generated_categories(foods: dict[str, FoodSpec]) -> list[str]:
    """Categories synthfood can make (rows with a generator), in table order."""
    return [name for name, spec in foods.items() if spec.generator]


def shape_families(foods: dict[str, FoodSpec]) -> dict[str, str]:
    """Category -> shape family: the generator synthfood makes it with (rows with one)."""
    return {name: spec.generator for name, spec in foods.items() if spec.generator}


def sample_size(spec: FoodSpec, rng: np.random.Generator) -> float:
    """Draw a size log-uniformly in [size_min, size_max] (metres, or mL for volume)."""
    if spec.size_min == spec.size_max:
        return float(spec.size_min)
    log_size = rng.uniform(math.log(spec.size_min), math.log(spec.size_max))
    return float(min(max(math.exp(log_size), spec.size_min), spec.size_max))


def _check_header(path: Path, header: list[str]) -> None:
    missing = [name for name in COLUMNS if name not in header]
    unknown = [name for name in header if name not in COLUMNS]
    duplicated = sorted({name for name in header if header.count(name) > 1})
    if missing:
        raise ConfigError(f"{path}: missing column(s) {', '.join(map(repr, missing))}")
    if unknown:
        raise ConfigError(
            f"{path}: unknown column(s) {', '.join(map(repr, unknown))}; expected {', '.join(COLUMNS)}"
        )
    if duplicated:
        raise ConfigError(f"{path}: duplicated column(s) {', '.join(map(repr, duplicated))}")


def _parse_row(path: Path, line_number: int, row: dict[str, str]) -> FoodSpec:
    category = row["category"]
    if not category:
        raise ConfigError(f"{path}: line {line_number}, column 'category': empty category")

    def fail(column: str, problem: str) -> ConfigError:
        return ConfigError(f"{path}: category {category!r}, column {column!r}: {problem}")

    for column in _TEXT_COLUMNS:
        if not row[column]:
            raise fail(column, "empty value")

    size_dim = row["size_dim"]
    if size_dim not in SIZE_DIMS:
        raise fail("size_dim", f"{size_dim!r} is not one of {', '.join(SIZE_DIMS)}")

    numbers: dict[str, float] = {}
    for column in _POSITIVE_COLUMNS:
        text = row[column]
        try:
            value = float(text)
        except ValueError:
            raise fail(column, f"{text!r} is not a number") from None
        if not math.isfinite(value) or value <= 0:
            raise fail(column, f"must be a positive number, got {text!r}")
        numbers[column] = value
    if numbers["size_min"] > numbers["size_max"]:
        raise fail(
            "size_min", f"size_min {numbers['size_min']:g} is larger than size_max {numbers['size_max']:g}"
        )

    portion_text = row["portion"].lower()
    if portion_text not in _TRUE_WORDS | _FALSE_WORDS:
        raise fail("portion", f"{row['portion']!r} is not true/false")

    if row["generator"]:
        _check_generator(path, category, row["generator"])
    return FoodSpec(
        category=category,
        generator=row["generator"],
        size_dim=size_dim,
        size_min=numbers["size_min"],
        size_max=numbers["size_max"],
        portion=portion_text in _TRUE_WORDS,
        fndds_code=row["fndds_code"],
        fndds_description=row["fndds_description"],
        density_g_per_ml=numbers["density_g_per_ml"],
        kcal_per_g=numbers["kcal_per_g"],
        size_source=row["size_source"],
        nutrition_source=row["nutrition_source"],
    )


def _check_generator(path: Path, category: str, generator: str) -> None:
    if generator not in GENERATORS:
        raise ConfigError(
            f"{path}: category {category!r}, column 'generator': unknown generator {generator!r}; "
            f"known: {', '.join(GENERATORS)}"
        )
