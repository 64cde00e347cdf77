"""What every dataset adapter shares: the scan tables, skips, frame picking, splits, units and meshes.

An adapter *scans* a layout on disk into two tables of **source** paths (cheap: folder
listings, a workbook or a CSV, so it can run while the workflow parses) and *measures*
one item's ground-truth mesh (loading, closing, unit conversion and volume; per item).
"""

from __future__ import annotations

import logging
import math
import re
from dataclasses import dataclass, field
from pathlib import Path
from typing import TYPE_CHECKING, Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from ..dataset import frame_ids, stratified_split
from ..errors import ConfigError, InputError
from ..io import cell_text
from ..units import METRES_PER_UNIT, ML_PER_CUBIC_METRE
from ..layout import check_item_id
from ..folds import proportional_counts, split_by_counts

if TYPE_CHECKING:
    import trimesh

LOG = logging.getLogger("realscale.adapters")

# One row per item: where its ground truth lives and what the source says about it.
SOURCE_ITEM_COLUMNS = [
    "item_id",
    "category",
    "split",
    "dataset",
    "gt_volume_ml",  # the source's own measurement (workbook, CSV); NaN = measure the mesh
    "source_mesh",  # "" when the dataset has no ground-truth mesh
    "mesh_units",  # m, cm, mm or in
    "texture",
    "food_code",
    "density_g_per_ml",  # the dataset's own measure of the item (its mass / volume), where it has one
    "kcal_per_g",
    "mass_g",  # the dataset's weighing of the item; NaN where it has none
    "has_plate",  # the photos show a plate of recorded size (plate-prior methods need one)
    "flag",  # the adapter's doubt about the source's numbers (e.g. an implausible density); kept, not dropped
]


def item_row(item_id: str, category: str, **known) -> dict:
    """A source-item row: what the dataset states, and "unknown" (NaN, "", no plate) for the rest."""
    row = {
        "item_id": item_id,
        "category": category,
        "gt_volume_ml": float("nan"),
        "source_mesh": "",
        "mesh_units": "",
        "texture": "",
        "food_code": "",
        "density_g_per_ml": float("nan"),
        "kcal_per_g": float("nan"),
        "mass_g": float("nan"),
        "has_plate": False,
        "flag": "",
    }
    unknown = set(known) - set(row)
    if unknown:
        raise TypeError(f"not source-item columns: {sorted(unknown)}")
    return {**row, **known}


def optional_mass(values, path, item_id: str) -> float:
    """The item's ``mass_g`` from a CSV's optional column (its cells for the item's rows): NaN
    where empty; an error where the rows disagree or it is not a number > 0."""
    cells = sorted({str(v).strip() for v in values if not pd.isna(v) and str(v).strip()})
    if not cells:
        return float("nan")
    masses = sorted({float(v) for v in pd.to_numeric(pd.Series(cells), errors="coerce")})
    if len(masses) != 1 or not masses[0] > 0:
        raise InputError(f"mass_g in {path} must be one number > 0 per item, got {cells}", path=path, item=item_id)
    return masses[0]


# One row per item/frame: canonical frame slot and the source files behind it, then what the
# source says about the photo ("" where it says nothing).
FRAME_DETAIL_COLUMNS = [
    "view",  # top / side
    "food_box",  # "x0,y0,x1,y1" in source-photo pixels: the segmenter's prompt
    "ref_object",  # a name in config/reference_objects.csv (the object in ref_box)
    "ref_box",  # "x0,y0,x1,y1" of the reference object in source-photo pixels
    "plate_objects",  # the known plates the photo may show: "white:<name>,coloured:<name>" (names in
    # config/reference_objects.csv); staging finds the plate and names the one it is
]
SOURCE_FRAME_COLUMNS = [
    "item_id",
    "frame_id",
    "source_frame",
    "source_photo",
    "source_mask",
    "source_camera",
    *FRAME_DETAIL_COLUMNS,
]
VIEWS = ("top", "side")



@dataclass(frozen=True)
class ScanSettings:
    """The dataset-level config every adapter obeys."""

    frames_per_item: int = 3
    seed: int = 0
    test_fraction: float = 0.25
    skip_invalid: bool = False


@dataclass
class Skips:
    """Invalid items: an error at once, or (``skip_invalid``) a logged skip that is counted and kept."""

    skip_invalid: bool
    log: Callable[[str], None] = LOG.warning
    records: list[dict] = field(default_factory=list)

    def add(self, error: InputError) -> None:
        if not self.skip_invalid:
            raise error
        self.records.append({"item_id": error.item or "", "path": error.path or "", "reason": error.message})
        self.log(f"skipped (dataset.skip_invalid): {error}")

    def leave_out(self, item_id: str, path: Path | str, reason: str) -> None:
        """An item the dataset itself rules out (no ground truth, excluded by config): recorded and logged, never an error."""
        self.records.append({"item_id": item_id, "path": str(path), "reason": reason})
        self.log(f"left out: item {item_id!r}: {reason}")

    def table(self) -> pd.DataFrame:
        return pd.DataFrame(self.records, columns=["item_id", "path", "reason"])


@dataclass
class DatasetScan:
    """An adapter's answer: items and frames with source paths, what was skipped, and notes for the run log."""

    name: str
    items: pd.DataFrame
    frames: pd.DataFrame
    skipped: pd.DataFrame
    notes: list[str] = field(default_factory=list)

    @property
    def frame_ids(self) -> list[str]:
        return sorted(self.frames.frame_id.unique())


def require_dir(path: Path, what: str) -> Path:
    if not path.is_dir():
        raise InputError(f"{what} {path} does not exist or is not a folder", path=path)
    return path


def require_file(path: Path, what: str, item: str | None = None) -> Path:
    if not path.is_file():
        raise InputError(f"{what} {path} is missing", path=path, item=item)
    return path


def resolve(path_text: str, base: Path) -> Path:
    """A CSV's path, relative to the CSV's own folder unless absolute."""
    path = Path(str(path_text).strip()).expanduser()
    return path if path.is_absolute() else base / path


def read_table(path: Path, required: Sequence[str], key: str) -> pd.DataFrame:
    """A user's CSV with its required columns; paths in it are relative to its folder."""
    if not path.is_file():
        raise InputError(f"CSV {path} ({key}) is missing", path=path)
    try:
        table = pd.read_csv(path, dtype=str, keep_default_na=False, skipinitialspace=True)
    except (pd.errors.ParserError, pd.errors.EmptyDataError, UnicodeDecodeError) as exc:
        raise InputError(f"cannot read CSV {path}: {exc}", path=path) from exc
    table.columns = [str(c).strip() for c in table.columns]
    missing = [c for c in required if c not in table.columns]
    if missing:
        raise InputError(f"CSV {path} lacks column(s) {missing}; its header is {list(table.columns)}", path=path)
    return table


def natural_key(text: str) -> list:
    """Sort ``frame_2`` before ``frame_10``."""
    return [int(part) if part.isdigit() else part.lower() for part in re.split(r"(\d+)", text)]


def pick_evenly(paths: Sequence[Path], how_many: int, sort: bool = True) -> list[Path]:
    """``how_many`` of ``paths`` (natural order unless ``sort`` is False), evenly spaced and centred."""
    ordered = sorted(paths, key=lambda p: natural_key(p.name)) if sort else list(paths)
    if how_many > len(ordered):
        raise ValueError("more frames wanted than available")
    return [ordered[math.floor((i + 0.5) * len(ordered) / how_many)] for i in range(how_many)]


def frame_rows(
    item_id: str,
    photos: Sequence[Path],
    settings: ScanSettings,
    masks: Sequence[Path | None] | None = None,
    cameras: Sequence[str] | None = None,
    where: Path | None = None,
    sort: bool = True,
    details: Sequence[Mapping[str, str]] | None = None,
    spread: bool = True,
) -> list[dict]:
    """Frame slots ``f00 ..`` for an item's photos; too few photos for ``dataset.frames_per_item`` is an error.

    ``details`` gives each photo's :data:`FRAME_DETAIL_COLUMNS` (view, boxes). ``spread`` picks
    evenly spaced photos; False takes the first ones (the caller has put them in its order of choice).
    """
    wanted = settings.frames_per_item
    if len(photos) < wanted:
        raise InputError(
            f"has {len(photos)} photo(s) in {where}, fewer than dataset.frames_per_item = {wanted}",
            path=where,
            item=item_id,
        )
    index = {p: i for i, p in enumerate(photos)}
    picked = pick_evenly(photos, wanted, sort) if spread else list(photos)[:wanted]
    rows = []
    for slot, photo in zip(frame_ids(wanted), picked):
        i = index[photo]
        mask = masks[i] if masks is not None else None
        extra = dict(details[i]) if details is not None else {}
        unknown = set(extra) - set(FRAME_DETAIL_COLUMNS)
        if unknown:
            raise TypeError(f"not frame detail columns: {sorted(unknown)}")
        rows.append(
            {
                "item_id": item_id,
                "frame_id": slot,
                "source_frame": photo.stem,
                "source_photo": str(photo),
                "source_mask": "" if mask is None else str(mask),
                "source_camera": "" if cameras is None else cameras[i],
                **{c: str(extra.get(c, "")) for c in FRAME_DETAIL_COLUMNS},
            }
        )
    return rows


def unphotographed_frame_rows(item_id: str, settings: ScanSettings) -> list[dict]:
    """Frame slots for an item the workflow photographs itself (no source photo yet)."""
    blank = {c: "" for c in SOURCE_FRAME_COLUMNS}
    return [{**blank, "item_id": item_id, "frame_id": slot} for slot in frame_ids(settings.frames_per_item)]


def stratified_split_count(item_ids: Sequence[str], categories: Sequence[str], seed: int, n_test: int) -> list[str]:
    """Seeded split with exactly ``n_test`` test items, spread over categories in proportion to their size.

    Each category with >= 2 items gets at least one test and one training item (when
    ``n_test`` allows); within a category, items are ranked by a hash of (seed, id), as in
    :func:`realscale.dataset.stratified_split`, so the split does not depend on row order.
    """
    if not 0 < n_test < len(item_ids):
        raise ConfigError(f"test item count must be between 1 and {len(item_ids) - 1} (items found), got {n_test}")
    return split_by_counts(item_ids, categories, seed, lambda sizes: proportional_counts(sizes, n_test, seed, at_least_one=True))


def read_split_file(path: Path, item_ids: Sequence[str]) -> list[str]:
    """Split from a file listing test ids (one per line, or a CSV with an ``item_id`` column); unknown ids refused."""
    require_file(path, "split file")
    lines = [line.strip() for line in path.read_text().splitlines()]
    lines = [line for line in lines if line and not line.startswith("#")]
    if lines and lines[0].split(",")[0].strip() == "item_id":
        lines = [line.split(",")[0].strip() for line in lines[1:]]
    test_ids = set(lines)
    unknown = sorted(test_ids - set(item_ids))
    if unknown:
        raise InputError(f"split file {path} lists ids that are not items of the dataset: {unknown[:10]}", path=path)
    if not test_ids:
        raise InputError(f"split file {path} lists no test ids", path=path)
    return ["test" if item in test_ids else "train" for item in item_ids]


def assign_split(
    items: pd.DataFrame,
    settings: ScanSettings,
    split_file: str = "",
    test_items: int = 0,
    splits: Mapping[str, str] | None = None,
) -> pd.DataFrame:
    """The split column: ``split_file`` if given, else exactly ``test_items`` test items, else the dataset's
    own ``splits`` (item id -> train/test) where it has one, else ``test_fraction``."""
    items = items.copy()
    if items.empty:
        items["split"] = []
        return items
    ids, cats = list(items.item_id), list(items.category)
    if split_file:
        items["split"] = read_split_file(Path(split_file), ids)
    elif test_items:
        items["split"] = stratified_split_count(ids, cats, settings.seed, int(test_items))
    elif splits is not None:
        missing = [item for item in ids if splits.get(item) not in ("train", "test")]
        if missing:
            raise ValueError(f"the dataset's own split has no train/test for items {missing[:10]}")
        items["split"] = [splits[item] for item in ids]
    else:
        items["split"] = stratified_split(ids, cats, settings.seed, settings.test_fraction)
    return items


def checked_id(item_id: str, where: Path) -> str:
    try:
        return check_item_id(item_id, source=str(where))
    except ConfigError as exc:
        raise InputError(str(exc), path=where, item=item_id) from None


def finish_scan(name: str, item_rows: list[dict], frame_rows_: list[dict], skips: Skips, settings: ScanSettings,
                split_file: str = "", test_items: int = 0, notes: list[str] | None = None,
                splits: Mapping[str, str] | None = None) -> DatasetScan:
    """Assemble the tables, add the split (``splits``: the dataset's own) and say how many items were found and skipped."""
    items = pd.DataFrame(item_rows, columns=[c for c in SOURCE_ITEM_COLUMNS if c != "split"])
    items["dataset"] = name
    if items.empty:
        raise InputError(f"dataset {name}: no valid items found ({len(skips.records)} skipped)")
    items = assign_split(items, settings, split_file, test_items, splits)[SOURCE_ITEM_COLUMNS]
    items["flag"] = items.flag.fillna("")  # rows built without item_row have no flag
    frames = pd.DataFrame(frame_rows_, columns=SOURCE_FRAME_COLUMNS)
    frames = frames[frames.item_id.isin(set(items.item_id))].reset_index(drop=True)
    notes = list(notes or [])
    counts = items.split.value_counts().to_dict()
    notes.insert(0, f"{name}: {len(items)} items ({counts}), {len(frames)} frames, {len(skips.records)} skipped")
    return DatasetScan(name=name, items=items.reset_index(drop=True), frames=frames, skipped=skips.table(), notes=notes)


# --------------------------------------------------------------------------- units and meshes


@dataclass(frozen=True)
class MeasuredMesh:
    """An item's ground-truth mesh in metres, closed, with how its volume was obtained."""

    mesh: trimesh.Trimesh
    volume_ml: float
    repair: str  # none | base_closed | holes_filled | voxel_remesh
    notes: dict


def metres_per_unit(units: str, item: str | None = None, path: Path | None = None) -> float:
    try:
        return METRES_PER_UNIT[str(units).strip().lower()]
    except KeyError:
        raise InputError(f"unknown units {units!r}; use one of {sorted(METRES_PER_UNIT)}", item=item, path=path) from None


def check_plausible_extent(mesh_m: trimesh.Trimesh, units: str, extent_range_m: Sequence[float], item: str, path: Path) -> None:
    """Refuse a mesh whose size in metres is implausible for a food/object: wrong declared units, usually."""
    largest = float(np.max(mesh_m.extents))
    low, high = float(extent_range_m[0]), float(extent_range_m[1])
    if low <= largest <= high:
        return
    raw = largest / METRES_PER_UNIT[units]
    # Suggest the unit that puts the size nearest the middle of the range (on a log scale).
    middle = math.sqrt(low * high)
    fits = sorted(
        (u for u, scale in METRES_PER_UNIT.items() if low <= raw * scale <= high),
        key=lambda u: abs(math.log(raw * METRES_PER_UNIT[u] / middle)),
    )
    hint = f" as {fits[0]} it would be {raw * METRES_PER_UNIT[fits[0]]:.3g} m across" if fits else ""
    raise InputError(
        f"mesh {path} is {largest:.3g} m across in its declared units {units!r}, outside the plausible "
        f"{low:g}-{high:g} m: wrong units?{hint}",
        item=item,
        path=path,
    )


def to_metres(mesh: trimesh.Trimesh, units: str, item: str, path: Path) -> trimesh.Trimesh:
    scaled = mesh.copy()
    scaled.apply_scale(metres_per_unit(units, item, path))
    return scaled


def _mesh():
    """realscale.mesh, imported when a mesh is measured: the parse reads every adapter, and the
    mesh module's trimesh costs ~1 s there; only staging jobs measure meshes."""
    from .. import mesh

    return mesh


def load_source_mesh(path: str | Path, texture: str = "") -> trimesh.Trimesh:
    """A source mesh, its UVs textured by ``texture`` (an image named beside it) where its own
    file names none; an OBJ's MTL or a GLB's baked texture comes with it."""
    mesh = _mesh().load_mesh(path)
    return _mesh().with_texture(mesh, texture) if texture else mesh


def closed_volume_ml(mesh_m: trimesh.Trimesh) -> MeasuredMesh:
    """Close a mesh in metres (cap holes, else voxel remesh) and measure it in mL."""
    mesh = _mesh()
    closed = mesh.clean_mesh(mesh_m)
    return MeasuredMesh(closed, float(abs(closed.volume)) * ML_PER_CUBIC_METRE, closed.metadata[mesh.REPAIR_KEY], {})


def closed_source_mesh(item: Mapping, extent_range_m: Sequence[float]) -> MeasuredMesh:
    """An item's source mesh in metres, refused when implausibly sized for its units, then closed and measured."""
    path = Path(item["source_mesh"])
    units = str(item["mesh_units"])
    mesh = to_metres(load_source_mesh(path, cell_text(item.get("texture"))), units, item["item_id"], path)
    check_plausible_extent(mesh, units, extent_range_m, item["item_id"], path)
    return closed_volume_ml(mesh)


def close_against_base(mesh_m: trimesh.Trimesh, z_up: bool | None = None) -> MeasuredMesh:
    """A scan turned z-up, its open cut capped on its base plane, and measured (:func:`mesh.close_against_base`)."""
    closed, repair, flipped = _mesh().close_against_base(mesh_m, z_up)
    return MeasuredMesh(closed, float(abs(closed.volume)) * ML_PER_CUBIC_METRE, repair, {"z_flipped": flipped})
