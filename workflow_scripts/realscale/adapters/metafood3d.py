"""MetaFood3D: meshes under 3D_Mesh/, frames under RGBD_videos/, nutrition in one workbook.

Layout (``root``)::

    3D_Mesh/<Category>/<object_id>/<any>.obj            exactly one .obj, metres, z vertical (either sign)
    RGBD_videos/<Category>/<object_id>/original/<frame>.<ext>
    RGBD_videos/<Category>/<object_id>/masks/<frame>.<ext>   same stem as the frame (optional)
    complete_dataset_nutrition_v2.xlsx

The workbook's ``Object_name`` holds the *category* and ``Food_Type`` the *object id*
(the names are swapped); ``Volume`` is in cm^3 = mL. Ids in the workbook have typos
(``carrrot_8``), so they are matched to folders tolerantly and the leftovers reported.
"""

from __future__ import annotations

import difflib
import re
from pathlib import Path
from typing import Callable, Mapping

import numpy as np
import pandas as pd

from ..errors import InputError
from ..io import cell_text
from .base import (
    DatasetScan,
    MeasuredMesh,
    ScanSettings,
    Skips,
    checked_id,
    close_against_base,
    load_source_mesh,
    finish_scan,
    frame_rows,
    require_dir,
    require_file,
    to_metres,
)

#: What this dataset has (adapters.ABILITY_NAMES): scanned meshes; its photos' plates are not masked.
ABILITIES = frozenset({"mesh"})

IMAGE_SUFFIXES = {".png", ".jpg", ".jpeg"}
# Our name -> the workbook's header (the workbook swaps category and id).
WORKBOOK_COLUMNS = {
    "category": "Object_name",
    "object_id": "Food_Type",
    "food_code": "FNDDS Food Code",
    "weight_g": "Weight (g)",
    "energy_kcal": "Energy (Kcal)",
    "volume_ml": "Volume",
}
FUZZY_CUTOFF = 0.85


def _squash(text: str) -> str:
    """Lower case, separators unified, repeated letters collapsed: ``Carrrot 8`` -> ``carot_8``."""
    text = re.sub(r"[\s\-]+", "_", str(text).strip().lower())
    return re.sub(r"(.)\1+", r"\1", text)


def read_workbook(path: Path) -> pd.DataFrame:
    """The workbook's rows under our column names; a missing column is an error naming it."""
    require_file(path, "MetaFood3D nutrition workbook")
    try:
        sheet = pd.read_excel(path, engine="openpyxl")
    except Exception as exc:  # openpyxl raises several types on a damaged file
        raise InputError(f"cannot read workbook {path}: {type(exc).__name__}: {exc}", path=path) from exc
    by_key = {re.sub(r"\s+", " ", str(c)).strip().lower(): c for c in sheet.columns}
    missing = [want for want in WORKBOOK_COLUMNS.values() if want.lower() not in by_key]
    if missing:
        raise InputError(
            f"workbook {path} lacks column(s) {missing}; its header is {[str(c) for c in sheet.columns]}", path=path
        )
    table = pd.DataFrame({ours: sheet[by_key[theirs.lower()]] for ours, theirs in WORKBOOK_COLUMNS.items()})
    table = table.dropna(subset=["object_id"])
    table["object_id"] = table.object_id.astype(str).str.strip()
    table["category"] = table.category.astype(str).str.strip()
    return table.reset_index(drop=True)


def match_ids(workbook_ids: list[str], workbook_categories: list[str], folders: Mapping[str, str]) -> tuple[dict, list]:
    """Map workbook ids to folder ids: exact, then squashed, then close spelling within the category.

    ``folders`` maps folder id -> folder category. Returns ({workbook id: (folder id, how)},
    [workbook ids left unmatched]); each folder is claimed at most once.
    """
    matched: dict[str, tuple[str, str]] = {}
    claimed: set[str] = set()
    squashed: dict[str, list[str]] = {}
    for folder in folders:
        squashed.setdefault(_squash(folder), []).append(folder)
    pending = []
    for wid in workbook_ids:
        if wid in folders and wid not in claimed:
            matched[wid] = (wid, "exact")
            claimed.add(wid)
        else:
            pending.append(wid)
    still = []
    for wid in pending:
        options = [f for f in squashed.get(_squash(wid), []) if f not in claimed]
        if len(options) == 1:
            matched[wid] = (options[0], "normalized")
            claimed.add(options[0])
        else:
            still.append(wid)
    category_of = dict(zip(workbook_ids, workbook_categories))
    unmatched = []
    for wid in still:
        same_category = [
            f for f, c in folders.items() if f not in claimed and _squash(c) == _squash(category_of[wid])
        ]
        close = difflib.get_close_matches(_squash(wid), [_squash(f) for f in same_category], n=2, cutoff=FUZZY_CUTOFF)
        if len(close) == 1 or (len(close) == 2 and close[0] != close[1]):
            folder = next(f for f in same_category if _squash(f) == close[0])
            matched[wid] = (folder, "fuzzy")
            claimed.add(folder)
        else:
            unmatched.append(wid)
    return matched, unmatched


def scan(cfg: Mapping, settings: ScanSettings, log: Callable[[str], None] = print) -> DatasetScan:
    root = require_dir(Path(cfg["root"]).expanduser(), "MetaFood3D root (dataset.metafood3d.root)")
    mesh_root = require_dir(root / "3D_Mesh", "MetaFood3D mesh folder")
    video_root = require_dir(root / "RGBD_videos", "MetaFood3D frame folder")
    workbook = read_workbook(root / cfg.get("workbook", "complete_dataset_nutrition_v2.xlsx"))
    skips = Skips(settings.skip_invalid, log)

    folders: dict[str, tuple[str, Path]] = {}  # object id -> (category, object folder)
    for category_dir in sorted(p for p in mesh_root.iterdir() if p.is_dir()):
        objects = sorted(p for p in category_dir.iterdir() if p.is_dir())
        if not any(any(o.glob("*.obj")) for o in objects):
            skips.add(InputError(f"category folder {category_dir} holds no meshes (no */*.obj)", path=category_dir))
            continue
        for obj in objects:
            folders[obj.name] = (category_dir.name, obj)
    if not folders:
        raise InputError(f"no meshes found under {mesh_root} (expected <Category>/<object_id>/*.obj)", path=mesh_root)

    matched, unmatched_rows = match_ids(
        list(workbook.object_id), list(workbook.category), {k: v[0] for k, v in folders.items()}
    )
    notes = []
    for wid, (folder, how) in matched.items():
        if how != "exact":
            notes.append(f"workbook id {wid!r} matched folder {folder!r} ({how})")
    if unmatched_rows:
        notes.append(f"{len(unmatched_rows)} workbook row(s) match no mesh folder: {unmatched_rows}")
    by_folder = {folder: wid for wid, (folder, _) in matched.items()}
    rows_by_id = workbook.set_index("object_id", drop=False)

    items, frames = [], []
    for object_id, (category, folder) in sorted(folders.items()):
        try:
            row = _item_row(object_id, category, folder, by_folder, rows_by_id, root)
            frames += _frames(object_id, video_root / category / object_id, settings)
            items.append(row)
        except InputError as exc:
            skips.add(exc if exc.item else exc.for_item(object_id))
    for note in notes:
        log(note)
    return finish_scan(
        "metafood3d", items, frames, skips, settings, cfg.get("split_file", ""), int(cfg.get("test_items", 0)), notes
    )


def _item_row(object_id: str, category: str, folder: Path, by_folder: dict, rows: pd.DataFrame, root: Path) -> dict:
    checked_id(object_id, folder)
    meshes = sorted(folder.glob("*.obj"))
    if len(meshes) != 1:
        raise InputError(f"mesh folder {folder} holds {len(meshes)} .obj files, expected exactly one", path=folder, item=object_id)
    if object_id not in by_folder:
        raise InputError(
            f"mesh folder {folder} has no row in the nutrition workbook (Food_Type column)", path=folder, item=object_id
        )
    row = rows.loc[by_folder[object_id]]
    if isinstance(row, pd.DataFrame):
        row = row.iloc[0]
    volume, weight, energy = (_number(row[k], k, object_id, root) for k in ("volume_ml", "weight_g", "energy_kcal"))
    if volume <= 0 or weight <= 0:
        raise InputError(f"workbook row has Volume {volume} and Weight {weight}; both must be > 0", item=object_id, path=root)
    textures = sorted(p for p in folder.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES)
    return {
        "item_id": object_id,
        "category": category,
        "gt_volume_ml": volume,
        "source_mesh": str(meshes[0]),
        "mesh_units": "m",
        "texture": str(textures[0]) if textures else "",
        "food_code": "" if pd.isna(row["food_code"]) else str(row["food_code"]).removesuffix(".0"),
        "density_g_per_ml": weight / volume,
        "kcal_per_g": energy / weight,
        "mass_g": weight,
        "has_plate": False,
    }


def _number(value, column: str, item: str, root: Path) -> float:
    try:
        number = float(value)
    except (TypeError, ValueError):
        number = float("nan")
    if not np.isfinite(number):
        raise InputError(f"workbook column {WORKBOOK_COLUMNS[column]!r} is not a number ({value!r})", item=item, path=root)
    return number


def _frames(object_id: str, video_dir: Path, settings: ScanSettings) -> list[dict]:
    original = video_dir / "original"
    if not original.is_dir():
        raise InputError(f"frame folder {original} is missing", path=original, item=object_id)
    photos = [p for p in original.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES]
    mask_dir = video_dir / "masks"
    masks = None
    if mask_dir.is_dir():
        by_stem = {p.stem: p for p in mask_dir.iterdir() if p.suffix.lower() in IMAGE_SUFFIXES}
        masks = [by_stem.get(p.stem) for p in photos]
    rows = frame_rows(object_id, photos, settings, masks=masks, where=original)
    if masks is not None:
        for row in rows:
            if not row["source_mask"]:
                raise InputError(
                    f"frame {row['source_photo']} has no mask with the same stem in {mask_dir}",
                    path=row["source_photo"],
                    item=object_id,
                    frame=row["frame_id"],
                )
    return rows


def measure(item: Mapping, cfg: Mapping, log: Callable[[str], None] = print) -> MeasuredMesh:
    """Close the scan against its base plane (z sign detected), and cross-check it against the workbook volume."""
    path = Path(item["source_mesh"])

    mesh = to_metres(load_source_mesh(path, cell_text(item.get("texture"))), item["mesh_units"], item["item_id"], path)
    measured = close_against_base(mesh)
    workbook = float(item["gt_volume_ml"])
    disagreement = 100.0 * (measured.volume_ml - workbook) / workbook
    log(
        f"{item['item_id']}: workbook {workbook:.1f} mL, closed mesh {measured.volume_ml:.1f} mL "
        f"({disagreement:+.1f}%), z {'flipped' if measured.notes['z_flipped'] else 'up'}, repair {measured.repair}"
    )
    notes = {**measured.notes, "mesh_volume_ml": measured.volume_ml, "volume_disagreement_pct": disagreement}
    return MeasuredMesh(measured.mesh, workbook, measured.repair, notes)
