"""The food table: the shipped CSV is valid, bad tables are rejected by name, sizes are log-uniform."""

from __future__ import annotations

import csv
import math
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import yaml

from realscale.errors import ConfigError
from realscale.foods import COLUMNS, FoodSpec, generated_categories, load_foods, sample_size
from realscale.synthfood.shapes import typical_volume_ml

FOODS_CSV = Path(__file__).resolve().parents[1] / "config" / "foods.csv"
CATEGORIES = {
    "apple", "orange", "lemon", "egg", "banana", "bread_slice", "cheese",
    "bagel", "muffin", "cookie", "sushi_roll", "cake_slice", "potato", "rice_mound",
}  # fmt: skip
#: ECUSTFD's foods that synthfood also makes, each with an existing generator's shape (config/sim2real.yaml).
ECUSTFD_LIKE = {
    "pear", "peach", "plum", "kiwi", "mango", "tomato", "litchi", "doughnut", "bread", "bun", "mooncake", "sachima",
}  # fmt: skip
#: ECUSTFD's foods that synthfood makes with a generator of their own.
ECUSTFD_OWN = {"grape", "fried_dough_twist"}


def read_rows() -> list[dict[str, str]]:
    with open(FOODS_CSV, newline="") as handle:
        return list(csv.DictReader(handle))


def write_rows(path: Path, rows: list[dict[str, str]], columns: list[str] | None = None) -> Path:
    columns = columns or list(rows[0])
    with open(path, "w", newline="") as handle:
        writer = csv.DictWriter(handle, fieldnames=columns, extrasaction="ignore")
        writer.writeheader()
        writer.writerows(rows)
    return path


def test_shipped_table_has_the_28_categories_with_sources():
    foods = load_foods(FOODS_CSV)
    # Every row has a generator: synthfood makes all 28 foods.
    assert generated_categories(foods) == list(foods)
    assert set(foods) == CATEGORIES | ECUSTFD_LIKE | ECUSTFD_OWN and len(foods) == 28
    assert {foods[name].generator for name in ECUSTFD_OWN} == ECUSTFD_OWN
    # The embedded default makes every food, so that its estimates have seen each one.
    config = yaml.safe_load((FOODS_CSV.parent / "config.yaml").read_text())
    assert config["dataset"]["synthfood"]["categories"] == "all"
    for spec in foods.values():
        assert isinstance(spec, FoodSpec)
        assert spec.size_min < spec.size_max
        assert spec.size_source and spec.nutrition_source
        assert 0.1 < spec.density_g_per_ml < 1.5
        assert 0.1 < spec.kcal_per_g < 9.0  # below pure fat
        if spec.size_dim != "volume":
            assert spec.size_max < 0.5, f"{spec.category} size must be in metres"


def test_energy_follows_volume_density_and_energy_density():
    rice = load_foods(FOODS_CSV)["rice_mound"]
    assert rice.mass_g(100.0) == pytest.approx(100.0 * rice.density_g_per_ml)
    assert rice.energy_kcal(100.0) == pytest.approx(100.0 * rice.density_g_per_ml * rice.kcal_per_g)


def test_min_larger_than_max_names_file_category_and_column(tmp_path):
    rows = read_rows()
    rows[3]["size_min"], rows[3]["size_max"] = "0.07", "0.05"
    bad = write_rows(tmp_path / "foods.csv", rows)
    with pytest.raises(ConfigError) as caught:
        load_foods(bad)
    message = str(caught.value)
    assert str(bad) in message and repr(rows[3]["category"]) in message and "'size_min'" in message


def test_negative_density_is_rejected_by_name(tmp_path):
    rows = read_rows()
    rows[0]["density_g_per_ml"] = "-0.8"
    bad = write_rows(tmp_path / "foods.csv", rows)
    with pytest.raises(ConfigError, match=r"'apple', column 'density_g_per_ml'"):
        load_foods(bad)


@pytest.mark.parametrize(
    "column, value", [("kcal_per_g", "0"), ("size_max", "abc"), ("portion", "maybe"), ("size_dim", "girth")]
)
def test_bad_values_name_their_column(tmp_path, column, value):
    rows = read_rows()
    rows[5][column] = value
    bad = write_rows(tmp_path / "foods.csv", rows)
    with pytest.raises(ConfigError, match=rf"{rows[5]['category']}', column '{column}'"):
        load_foods(bad)


def test_unknown_column_is_rejected_by_name(tmp_path):
    rows = read_rows()
    for row in rows:
        row["colour"] = "red"
    bad = write_rows(tmp_path / "foods.csv", rows)
    with pytest.raises(ConfigError, match="unknown column.*'colour'") as caught:
        load_foods(bad)
    assert str(bad) in str(caught.value)


def test_missing_column_is_rejected_by_name(tmp_path):
    rows = read_rows()
    bad = write_rows(tmp_path / "foods.csv", rows, [c for c in COLUMNS if c != "kcal_per_g"])
    with pytest.raises(ConfigError, match="missing column.*'kcal_per_g'"):
        load_foods(bad)


def test_duplicate_category_is_rejected(tmp_path):
    rows = read_rows()
    bad = write_rows(tmp_path / "foods.csv", rows + [rows[2]])
    with pytest.raises(ConfigError, match=rf"'{rows[2]['category']}'.*duplicate"):
        load_foods(bad)


def test_reading_the_table_does_not_import_trimesh():
    """Generator names are checked against foods.GENERATORS, not the shapes module (~1.8 s of trimesh)."""
    code = "import sys; from realscale.foods import load_foods; load_foods(sys.argv[1]); print('trimesh' in sys.modules)"
    found = subprocess.run(
        [sys.executable, "-c", code, str(FOODS_CSV)],
        cwd=FOODS_CSV.parents[1] / "workflow_scripts", capture_output=True, text=True, check=True,
    )
    assert found.stdout.strip() == "False"


def test_unknown_generator_is_rejected(tmp_path):
    rows = read_rows()
    rows[1]["generator"] = "dodecahedron"
    bad = write_rows(tmp_path / "foods.csv", rows)
    with pytest.raises(ConfigError, match=r"'orange', column 'generator'.*dodecahedron"):
        load_foods(bad)


def test_missing_file_is_a_config_error(tmp_path):
    with pytest.raises(ConfigError, match="not found"):
        load_foods(tmp_path / "nope.csv")


def test_sizes_are_log_uniform_within_the_range():
    spec = load_foods(FOODS_CSV)["cheese"]
    rng = np.random.default_rng(0)
    sizes = np.array([sample_size(spec, rng) for _ in range(4000)])
    assert sizes.min() >= spec.size_min and sizes.max() <= spec.size_max
    geometric_mean = math.sqrt(spec.size_min * spec.size_max)
    arithmetic_mean = 0.5 * (spec.size_min + spec.size_max)
    # Log-uniform: the median sits at the geometric mean, far below the arithmetic mean.
    assert np.median(sizes) == pytest.approx(geometric_mean, rel=0.05)
    assert np.median(sizes) < 0.7 * arithmetic_mean
    # Equal counts per decade-fraction: log sizes are uniform.
    log_position = np.log(sizes / spec.size_min) / np.log(spec.size_max / spec.size_min)
    counts, _ = np.histogram(log_position, bins=4, range=(0, 1))
    assert counts.min() > 0.85 * counts.max()


def test_sampling_is_deterministic_given_the_rng():
    spec = load_foods(FOODS_CSV)["apple"]
    assert sample_size(spec, np.random.default_rng(3)) == sample_size(spec, np.random.default_rng(3))


def test_typical_volume_is_the_middle_of_the_range():
    foods = load_foods(FOODS_CSV)
    assert typical_volume_ml(foods["rice_mound"]) == pytest.approx((45 + 450) / 2)
    assert typical_volume_ml(foods["pear"]) == pytest.approx((140 + 240) / 2)
    # A diameter range goes through the category's shape: an 8 cm apple is near a sphere's volume.
    apple = typical_volume_ml(foods["apple"])
    sphere = 4 / 3 * 3.14159 * 4.0**3
    assert 0.6 * sphere < apple < 1.1 * sphere


def test_rows_without_a_generator_are_not_generated(tmp_path):
    rows = read_rows()
    rows[0]["generator"] = ""
    foods = load_foods(write_rows(tmp_path / "foods.csv", rows))
    assert rows[0]["category"] not in generated_categories(foods)
    with pytest.raises(ConfigError, match="needs a generator"):
        typical_volume_ml(foods[rows[0]["category"]])
