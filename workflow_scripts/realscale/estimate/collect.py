"""estimates/all.csv: one row per food of every estimated photo."""

from __future__ import annotations

from pathlib import Path
from typing import Sequence

import pandas as pd

from ..io import read_json, write_csv
from ..user_inputs import unit_parts


def _photo_answers(first_json: str) -> list[tuple[str, dict]]:
    """The answers of a photo's foods, from its first food's: ``[(unit, answer), ...]``."""
    first = read_json(first_json)
    units = [food["name"] for food in first.get("foods", [])[1:]]
    return [(first["name"], first)] + [(unit, read_json(Path(first_json).with_name(f"{unit}.json"))) for unit in units]


def collect_estimates(json_paths: Sequence[str], out_csv: str) -> None:
    """One row per food of each photo, from the photos' (first foods') answers."""
    rows = []
    for unit, answer in (pair for path in json_paths for pair in _photo_answers(path)):
        photo, index = unit_parts(unit)
        rows.append(
            {
                "name": answer["name"],
                "photo": photo,
                "food": index,
                "category": answer["category"],
                "method": answer.get("method", ""),
                "volume_ml": answer["volume_ml"],
                "volume_ml_std": answer["volume_ml_std_over_views"],
                "interval_lo_ml": (answer.get("interval_ml") or [None, None])[0],
                "interval_hi_ml": (answer.get("interval_ml") or [None, None])[1],
                "volume_source": answer.get("volume_source", "model"),
                "model_volume_ml": answer.get("model_volume_ml", answer["volume_ml"]),
                "mass_g": answer.get("mass_g"),
                "kcal": answer["kcal"],
                "kcal_lo": (answer.get("kcal_interval") or [None, None])[0],
                "kcal_hi": (answer.get("kcal_interval") or [None, None])[1],
                "kcal_reason": answer["kcal_reason"],
                "mesh": answer["mesh"],
                "confident": answer["confident"],
                "food_source": (answer.get("food_found") or {}).get("source", ""),
                "category_source": (answer.get("category_found") or {}).get("source", ""),
                "scale_object": (answer.get("reference_object") or {}).get("name", ""),
                "scale_source": (answer.get("reference_object") or {}).get("source", ""),
                "view": (answer.get("view") or {}).get("view", ""),
                "note": answer["photo"].get("note", ""),
            }
        )
    write_csv(out_csv, pd.DataFrame(rows))
