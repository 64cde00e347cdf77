"""A CSV of real-scale meshes (scans, CAD) that the workflow photographs itself.

Columns: ``item_id, category, mesh_path`` and optionally ``texture``, ``volume_ml``, ``mass_g``
(the item weighed) and ``units`` (m, cm, mm or in; default ``dataset.meshes_csv.units``). Paths are relative to
the CSV's folder. Without ``volume_ml`` the volume is the closed mesh's.
"""

from __future__ import annotations

import math
from pathlib import Path
from typing import Callable, Mapping

import pandas as pd

from ..errors import InputError
from ..io import number_or_nan
from .base import DatasetScan, MeasuredMesh, ScanSettings, Skips, checked_id
from .base import closed_source_mesh, finish_scan, item_row, metres_per_unit, optional_mass, read_table
from .base import resolve, unphotographed_frame_rows

#: What this dataset has (adapters.ABILITY_NAMES): the workflow photographs the meshes on synthfood's plates.
ABILITIES = frozenset({"mesh", "plates"})

REQUIRED = ["item_id", "category", "mesh_path"]


def scan(cfg: Mapping, settings: ScanSettings, log: Callable[[str], None] = print) -> DatasetScan:
    path = Path(cfg["csv"]).expanduser()
    table = read_table(path, REQUIRED, "dataset.meshes_csv.csv")
    skips = Skips(settings.skip_invalid, log)
    default_units = cfg.get("units", "m")
    items, frames = [], []
    for number, row in table.iterrows():
        item_id = str(row["item_id"]).strip()
        try:
            checked_id(item_id, path)
            mesh = resolve(row["mesh_path"], path.parent)
            if not mesh.is_file():
                raise InputError(f"mesh {mesh} (row {number + 2} of {path}) is missing", path=mesh, item=item_id)
            units = _cell(row, "units") or default_units
            metres_per_unit(units, item_id, path)
            texture = _cell(row, "texture")
            if texture and not resolve(texture, path.parent).is_file():
                raise InputError(f"texture {resolve(texture, path.parent)} is missing", path=path, item=item_id)
            volume = _cell(row, "volume_ml")
            if volume and not float(volume) > 0:
                raise InputError(f"volume_ml {volume} in {path} must be > 0", path=path, item=item_id)
            items.append(
                item_row(
                    item_id,
                    str(row["category"]).strip(),
                    gt_volume_ml=float(volume) if volume else float("nan"),
                    source_mesh=str(mesh),
                    mesh_units=units,
                    texture=str(resolve(texture, path.parent)) if texture else "",
                    has_plate=True,
                    mass_g=optional_mass([row.get("mass_g", "")], path, item_id),
                )
            )
            frames += unphotographed_frame_rows(item_id, settings)
        except InputError as exc:
            skips.add(exc)
    return finish_scan("meshes_csv", items, frames, skips, settings, cfg.get("split_file", ""), int(cfg.get("test_items", 0)))


def _cell(row: pd.Series, column: str) -> str:
    value = row.get(column, "")
    return "" if pd.isna(value) else str(value).strip()


def measure(item: Mapping, cfg: Mapping, log: Callable[[str], None] = print) -> MeasuredMesh:
    """The mesh in metres, closed; refused when its size is implausible for its declared units."""
    measured = closed_source_mesh(item, cfg.get("plausible_extent_m", (0.005, 1.0)))
    given = number_or_nan(item["gt_volume_ml"])
    if math.isfinite(given):  # the CSV's volume wins over the mesh's
        log(f"{item['item_id']}: {given:.1f} mL from the CSV, mesh {measured.volume_ml:.1f} mL, repair {measured.repair}")
        return MeasuredMesh(measured.mesh, given, measured.repair, {"mesh_volume_ml": measured.volume_ml})
    log(f"{item['item_id']}: {measured.volume_ml:.1f} mL from the mesh ({item['mesh_units']}), repair {measured.repair}")
    return measured
