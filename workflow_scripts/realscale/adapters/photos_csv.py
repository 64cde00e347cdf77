"""A CSV of real photos with measured volumes and no ground-truth mesh.

Columns: ``item_id, category, photo, gt_volume_ml`` and optionally ``mask``, ``frame_id``,
``box`` (the food's ``x0,y0,x1,y1`` in photo pixels, GrabCut's prompt), ``view`` (top or side),
``ref_object`` (a name in config/reference_objects.csv) and ``ref_box`` (its box), and
``mass_g`` (the item weighed: mass metrics, and its true kcal); one row per
photo (several rows per item for several frames). Paths are relative to the CSV's folder.
With no mesh, only the silhouette, command and external reconstructors
apply; the oracle is refused.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Mapping

import pandas as pd

from ..errors import InputError
from ..segment.boxes import checked_box
from .base import VIEWS, DatasetScan, ScanSettings, Skips, checked_id, finish_scan
from .base import frame_rows, item_row, natural_key, optional_mass, read_table, resolve

#: What this dataset has (adapters.ABILITY_NAMES): photos and volumes only.
ABILITIES = frozenset()

REQUIRED = ["item_id", "category", "photo", "gt_volume_ml"]
RECONSTRUCTORS = ("silhouette", "command", "external")


def scan(cfg: Mapping, settings: ScanSettings, log: Callable[[str], None] = print) -> DatasetScan:
    path = Path(cfg["csv"]).expanduser()
    table = read_table(path, REQUIRED, "dataset.photos_csv.csv")
    table["item_id"] = table.item_id.astype(str).str.strip()
    skips = Skips(settings.skip_invalid, log)
    items, frames = [], []
    for item_id, rows in table.groupby("item_id", sort=True):
        try:
            checked_id(item_id, path)
            categories = sorted(set(rows.category.astype(str).str.strip()))
            volumes = sorted(set(pd.to_numeric(rows.gt_volume_ml, errors="coerce")))
            if len(categories) != 1 or len(volumes) != 1:
                raise InputError(f"rows of {path} disagree on category {categories} or gt_volume_ml {volumes}", path=path, item=item_id)
            if not volumes[0] > 0:
                raise InputError(f"gt_volume_ml in {path} must be a number > 0, got {rows.gt_volume_ml.iloc[0]!r}", path=path, item=item_id)
            if "frame_id" in rows and (rows.frame_id.str.strip() != "").all():
                rows = rows.loc[sorted(rows.index, key=lambda i: natural_key(rows.frame_id[i]))]
            photos, masks, details, labels = [], [], [], {}
            for _, row in rows.iterrows():
                photo = resolve(row["photo"], path.parent)
                if not photo.is_file():
                    raise InputError(f"photo {photo} listed in {path} is missing", path=photo, item=item_id)
                mask_text = str(row.get("mask", "")).strip()
                mask = resolve(mask_text, path.parent) if mask_text else None
                if mask is not None and not mask.is_file():
                    raise InputError(f"mask {mask} listed in {path} is missing", path=mask, item=item_id)
                photos.append(photo)
                masks.append(mask)
                details.append(_details(row, path, item_id))
                labels[photo] = str(row.get("frame_id", "")).strip() or photo.stem
            picked = frame_rows(item_id, photos, settings, masks=masks, where=path, sort=False, details=details)
            for record in picked:
                record["source_frame"] = labels[Path(record["source_photo"])]
            frames += picked
            items.append(
                item_row(
                    item_id, categories[0], gt_volume_ml=float(volumes[0]), mass_g=optional_mass(rows.get("mass_g", []), path, item_id)
                )
            )
        except InputError as exc:
            skips.add(exc)
    return finish_scan("photos_csv", items, frames, skips, settings, cfg.get("split_file", ""), int(cfg.get("test_items", 0)))


def _details(row: pd.Series, path: Path, item_id: str) -> dict:
    """A photo's optional view, food box and reference object; "" where the CSV says nothing."""
    view = str(row.get("view", "")).strip().lower()
    if view not in ("", *VIEWS):
        raise InputError(f"view {view!r} in {path} is not one of {list(VIEWS)} (or empty)", path=path, item=item_id)
    ref_object = str(row.get("ref_object", "")).strip()
    ref_box = checked_box(row.get("ref_box", ""), path, item_id, "ref_box")
    if bool(ref_object) != bool(ref_box):
        raise InputError(
            f"ref_object and ref_box in {path} go together; got {ref_object!r} and {ref_box!r}", path=path, item=item_id
        )
    food_box = checked_box(row.get("box", ""), path, item_id, "box")
    return {"view": view, "food_box": food_box, "ref_object": ref_object, "ref_box": ref_box}
