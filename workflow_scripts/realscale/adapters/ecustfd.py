"""ECUSTFD (Liang & Li 2017, arXiv:1705.07632): phone photos of a food beside a 1-yuan coin, top and side views.

Layout (``root``)::

    JPEGImages/<food><NNN><T|S>(<k>).JPG    apple001T(1).JPG: item apple001, T top / S (or s) side view, shot k
    Annotations/<same stem>.xml             Pascal VOC boxes: one <object> per food and one named ``coin``
    ImageSets/Main/{trainval,test}.txt      photo stems of the dataset's own split
    density.xls                             one sheet per food; columns id, type, volume, weight

One item per physical food (``apple001``), with the measured volume and mass of the
workbook. The volume header says mm^3 but the numbers are mL (apple001: 310 at 244.5 g).
``mix*`` photos (and any XML with two foods) show two foods measured apart, so they are left
out. The coin is the 1-yuan coin, 25.0 mm across (``coin_cny_1yuan`` in
config/reference_objects.csv). There is no ground-truth mesh.

The scan runs while the workflow parses, so it reads the workbook once, lists the photos and
parses only the XMLs of the photos it picks (about ``frames_per_item`` per item).
"""

from __future__ import annotations

import math
import re
import xml.etree.ElementTree as ET
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Callable, Mapping

import xlrd

from ..errors import ConfigError, InputError
from ..segment.boxes import box_text
from .base import VIEWS, DatasetScan, ScanSettings, Skips, checked_id, finish_scan
from .base import frame_rows, item_row, natural_key, require_dir, require_file

#: What this dataset has (adapters.ABILITY_NAMES): no mesh; plates are found in its photos at staging.
ABILITIES = frozenset({"plates"})

# The dataset's food spellings -> the category names of config/foods.csv.
CATEGORY_NAMES = {"qiwi": "kiwi", "fired_dough_twist": "fried_dough_twist"}
STEM = re.compile(r"^(?P<food>[A-Za-z_]+?)(?P<number>\d+)(?P<view>[TtSs])\((?P<shot>\d+)\)$")
VIEW_LETTERS = {"t": "top", "s": "side"}
MIXED_FOOD = "mix"
COIN = "coin"  # the VOC object name of the coin
REF_OBJECT = "coin_cny_1yuan"  # its row in config/reference_objects.csv
# The dataset's two plates (README: a white plate 20.7 cm across, a red one 18.7 cm), by colour.
PLATE_OBJECTS = "white:plate_ecustfd_white,coloured:plate_ecustfd_red"
PHOTO_SUFFIXES = {".jpg", ".jpeg"}
WORKBOOK = "density.xls"
# Header cells of each workbook sheet, matched by how they begin (lower case).
WORKBOOK_COLUMNS = {"item_id": "id", "food": "type", "volume_ml": "volume", "mass_g": "weight"}
DEFAULTS = {
    "split_file": "",
    "test_items": 0,
    "views": list(VIEWS),
    "max_density_g_per_ml": 1.3,
    "include_flagged": True,
}


@dataclass(frozen=True)
class WorkbookRow:
    item_id: str
    food: str
    volume_ml: float
    mass_g: float
    where: str  # sheet and row, for messages


@dataclass
class Photo:
    """One photo of an item, with what its annotation says."""

    path: Path
    view: str
    food: str  # the food its XML names (the stem's letters where it has no XML or no food box)
    xml: Path | None
    food_box: str = ""
    ref_box: str = ""
    clipped: bool = False  # a box reached past the photo's edge and was cut to it


@dataclass
class Tally:
    """What the scan left out or repaired, for the notes."""

    mixed_photos: int = 0
    unnamed_photos: list[str] = field(default_factory=list)
    without_xml: int = 0
    without_coin: int = 0
    clipped: int = 0
    in_both: list[str] = field(default_factory=list)
    in_neither: list[str] = field(default_factory=list)
    flagged: list[str] = field(default_factory=list)


def scan(cfg: Mapping, settings: ScanSettings, log: Callable[[str], None] = print) -> DatasetScan:
    cfg = {**DEFAULTS, **cfg}
    if not str(cfg.get("root", "")).strip():
        raise ConfigError("dataset.ecustfd.root is empty: set it to the folder holding JPEGImages/ and Annotations/")
    root = require_dir(Path(cfg["root"]).expanduser(), "ECUSTFD root (dataset.ecustfd.root)")
    photo_dir = require_dir(root / "JPEGImages", "ECUSTFD photo folder")
    xml_dir = root / "Annotations"
    views = _views(cfg["views"])
    workbook_path = root / WORKBOOK
    workbook, mixed_rows = read_workbook(workbook_path)
    skips = Skips(settings.skip_invalid, log)
    tally = Tally()

    by_item = _photos_by_item(photo_dir, views, tally)
    own_split = None if (cfg["split_file"] or int(cfg["test_items"])) else _own_split(root, by_item, tally)

    items, frames = [], []
    for item_id in sorted(by_item, key=natural_key):
        try:
            scanned = _scan_item(
                item_id, by_item[item_id], workbook, workbook_path, xml_dir, photo_dir, cfg, settings, skips, tally
            )
        except InputError as exc:
            skips.add(exc if exc.item else exc.for_item(item_id))
            continue
        if scanned is not None:
            record, rows = scanned
            frames += rows
            items.append(record)
    kept = {r["item_id"] for r in items}
    tally.in_both = [i for i in tally.in_both if i in kept]
    tally.in_neither = [i for i in tally.in_neither if i in kept]
    unphotographed = sorted(set(workbook) - set(by_item), key=natural_key)
    notes = _notes(tally, unphotographed, len(mixed_rows), views, cfg, workbook_path)
    for note in notes:
        log(note)
    splits = None if own_split is None else {k: v for k, v in own_split.items() if k in kept}
    return finish_scan(
        "ecustfd", items, frames, skips, settings, cfg["split_file"], int(cfg["test_items"]), notes, splits=splits
    )


def _scan_item(
    item_id: str,
    photos: list[Photo],
    workbook: Mapping[str, WorkbookRow],
    workbook_path: Path,
    xml_dir: Path,
    photo_dir: Path,
    cfg: Mapping,
    settings: ScanSettings,
    skips: Skips,
    tally: Tally,
) -> tuple[dict, list[dict]] | None:
    """One item's record and frame rows, or None where it is left out (``skips`` is told why)."""
    checked_id(item_id, photo_dir)
    row = workbook.get(item_id)
    if row is None:
        skips.leave_out(item_id, photos[0].path, f"has photos in {photo_dir} but no row in {workbook_path}")
        return None
    picked = _pick(item_id, photos, xml_dir, photo_dir, settings, tally)
    stray = next((p for p in picked if p.food != row.food), None)
    if stray is not None:
        where = stray.xml or stray.path
        skips.leave_out(
            item_id,
            where,
            f"{where} names food {stray.food!r}, not in {workbook_path} for {item_id} ({row.where}: {row.food!r})",
        )
        return None
    record = _item(item_id, row, float(cfg["max_density_g_per_ml"]), workbook_path)
    if record["flag"]:
        tally.flagged.append(item_id)
        if not cfg["include_flagged"]:
            skips.leave_out(item_id, workbook_path, f"{record['flag']} (dataset.ecustfd.include_flagged is false)")
            return None
    rows = _frame_rows(item_id, picked, photo_dir, settings)
    tally.without_xml += sum(p.xml is None for p in picked)
    tally.without_coin += sum(p.xml is not None and not p.ref_box for p in picked)
    tally.clipped += sum(p.clipped for p in picked)
    return record, rows


def _views(wanted) -> list[str]:
    views = [str(v).strip().lower() for v in wanted]
    unknown = sorted(set(views) - set(VIEWS))
    if unknown or not views:
        raise ConfigError(f"dataset.ecustfd.views must be a non-empty list of {list(VIEWS)}, got {list(wanted)}")
    return views


def read_workbook(path: Path) -> tuple[dict[str, WorkbookRow], list[WorkbookRow]]:
    """The workbook's single-food rows by item id, and its rows of mixed plates (left out of the
    dataset; a benchmark of several foods in one photo reads them), one per food.

    Every sheet is read (one per food); a sheet whose header lacks a column is an error naming it.
    """
    require_file(path, "ECUSTFD workbook")
    try:
        book = xlrd.open_workbook(str(path))
    except Exception as exc:  # xlrd raises several types on a damaged file
        raise InputError(f"cannot read workbook {path}: {type(exc).__name__}: {exc}", path=path) from exc
    rows: dict[str, WorkbookRow] = {}
    mixed: list[WorkbookRow] = []
    for sheet in book.sheets():
        if sheet.nrows == 0:
            continue
        header = [str(v).strip().lower() for v in sheet.row_values(0)]
        column = {}
        for ours, theirs in WORKBOOK_COLUMNS.items():
            found = [i for i, h in enumerate(header) if h.startswith(theirs)]
            if not found:
                raise InputError(
                    f"workbook {path}, sheet {sheet.name!r}: no column {theirs!r} in header {header}", path=path
                )
            column[ours] = found[0]
        for r in range(1, sheet.nrows):
            values = sheet.row_values(r)
            item_id = str(values[column["item_id"]]).strip()
            if not item_id:
                continue
            where = f"sheet {sheet.name!r} row {r + 1}"
            row = WorkbookRow(
                item_id,
                str(values[column["food"]]).strip(),
                _number(values[column["volume_ml"]]),
                _number(values[column["mass_g"]]),
                where,
            )
            if _food_of(item_id) == MIXED_FOOD:
                mixed.append(row)
                continue
            earlier = rows.get(item_id)
            if earlier is not None and (earlier.volume_ml, earlier.mass_g, earlier.food) != (
                row.volume_ml,
                row.mass_g,
                row.food,
            ):
                raise InputError(
                    f"workbook {path} has two different rows for {item_id!r} ({earlier.where}, {where})",
                    path=path,
                    item=item_id,
                )
            rows.setdefault(item_id, row)
    return rows, mixed


def _food_of(item_id: str) -> str:
    """The food letters of an item id: ``fired_dough_twist003`` -> ``fired_dough_twist``."""
    return item_id.rstrip("0123456789")


def _number(value) -> float:
    try:
        return float(value)
    except (TypeError, ValueError):
        return float("nan")


def _photos_by_item(photo_dir: Path, views: list[str], tally: Tally) -> dict[str, list[Photo]]:
    """The single-food photos of the kept views, by item id; ``mix`` photos and unknown names are counted."""
    by_item: dict[str, list[Photo]] = {}
    for path in sorted(photo_dir.iterdir(), key=lambda p: natural_key(p.name)):  # listing order varies
        if path.suffix.lower() not in PHOTO_SUFFIXES:
            continue
        match = STEM.match(path.stem)
        if match is None:
            tally.unnamed_photos.append(path.name)
            continue
        food = match.group("food")
        if food == MIXED_FOOD:
            tally.mixed_photos += 1
            continue
        view = VIEW_LETTERS[match.group("view").lower()]
        if view in views:
            by_item.setdefault(food + match.group("number"), []).append(Photo(path, view, food, None))
    return by_item


def _own_split(root: Path, by_item: Mapping[str, list[Photo]], tally: Tally) -> dict[str, str]:
    """The dataset's split: test if any photo is in test.txt; an item with photos in both lists is tested."""
    lists = root / "ImageSets" / "Main"
    listed = {}
    for name in ("test", "trainval"):
        path = lists / f"{name}.txt"
        if not path.is_file():
            raise InputError(
                f"ECUSTFD split list {path} is missing; set dataset.ecustfd.split_file or test_items instead", path=path
            )
        listed[name] = set(path.read_text().split())
    split = {}
    for item_id, photos in by_item.items():
        stems = {p.path.stem for p in photos}
        test, train = bool(stems & listed["test"]), bool(stems & listed["trainval"])
        if test and train:
            tally.in_both.append(item_id)
        elif not test and not train:
            tally.in_neither.append(item_id)
        split[item_id] = "test" if test else "train"
    return split


def _annotated(photo: Photo, xml_dir: Path, item_id: str, tally: Tally) -> Photo | None:
    """The photo with its XML's food and coin boxes; None (counted as mixed) if the XML shows two foods."""
    xml = xml_dir / f"{photo.path.stem}.xml"
    if not xml.is_file():
        return photo  # kept without boxes: coin methods leave it out
    try:
        annotation = ET.parse(xml).getroot()
    except ET.ParseError as exc:
        raise InputError(f"cannot parse annotation {xml}: {exc}", path=xml, item=item_id) from None
    size_node = annotation.find("size")
    size = (
        (0, 0) if size_node is None else (_integer(size_node.findtext("width")), _integer(size_node.findtext("height")))
    )
    foods, coins = [], []
    for obj in annotation.iter("object"):
        name = (obj.findtext("name") or "").strip()
        (coins if name == COIN else foods).append((name, _box(obj, name, size, xml, item_id)))
    if len(foods) > 1:
        tally.mixed_photos += 1
        return None
    photo = replace(photo, xml=xml)
    if foods:
        photo.food, (photo.food_box, clipped) = foods[0]
        photo.clipped |= clipped
    if len(coins) == 1:  # two coins: which is the 1-yuan one is unknown, so neither is used
        photo.ref_box, clipped = coins[0][1]
        photo.clipped |= clipped
    return photo


def _integer(text: str | None) -> int:
    try:
        return int(float(text or 0))
    except ValueError:
        return 0


def _box(obj: ET.Element, name: str, size: tuple[int, int], xml: Path, item_id: str) -> tuple[str, bool]:
    """An object's box as "x0,y0,x1,y1" and whether it was clipped to the photo; no area is an error naming the XML."""
    box = obj.find("bndbox")
    try:
        values = [float((None if box is None else box.findtext(k)) or "nan") for k in ("xmin", "ymin", "xmax", "ymax")]
    except ValueError:
        values = [float("nan")] * 4
    if not all(math.isfinite(v) for v in values):
        raise InputError(f"annotation {xml}: the {name!r} box is not four numbers", path=xml, item=item_id)
    x0, y0, x1, y1 = values
    width, height = size
    # Annotators drag boxes a little past the edge (qiwi007S(1) does): cut them to the photo.
    cut = [max(x0, 0.0), max(y0, 0.0), min(x1, width) if width else x1, min(y1, height) if height else y1]
    if not (cut[2] > cut[0] and cut[3] > cut[1]):
        raise InputError(
            f"annotation {xml}: the {name!r} box {box_text(values)} has no area inside the {width}x{height} photo",
            path=xml,
            item=item_id,
        )
    return box_text(cut), cut != values


def _item(item_id: str, row: WorkbookRow, max_density: float, workbook: Path) -> dict:
    if not (row.volume_ml > 0 and row.mass_g > 0):
        raise InputError(
            f"workbook {workbook}, {row.where}: volume {row.volume_ml} and weight {row.mass_g} must both be numbers > 0",
            path=workbook,
            item=item_id,
        )
    food = _food_of(item_id)
    density = row.mass_g / row.volume_ml
    flag = ""
    if density > max_density:
        flag = f"implausible density {density:.2f} g/mL (mass {row.mass_g:g} g / volume {row.volume_ml:g} mL)"
    return item_row(
        item_id,
        CATEGORY_NAMES.get(food, food),
        gt_volume_ml=row.volume_ml,
        density_g_per_ml=density,
        mass_g=row.mass_g,
        flag=flag,
    )


def _pick(
    item_id: str, photos: list[Photo], xml_dir: Path, photo_dir: Path, settings: ScanSettings, tally: Tally
) -> list[Photo]:
    """``frames_per_item`` single-food photos, top and side views in turn (top first, each in natural order).

    Taking the views in turn keeps any frame count balanced. Annotations are read in that order
    only until enough photos are found, so the scan reads about frames_per_item XMLs per item.
    """
    queues = {
        view: iter(sorted((p for p in photos if p.view == view), key=lambda p: natural_key(p.path.stem)))
        for view in VIEWS
    }
    picked: list[Photo] = []
    while queues and len(picked) < settings.frames_per_item:
        for view in list(queues):
            if len(picked) == settings.frames_per_item:
                break
            # The view's next photo with one food; a view with none left drops out of the turns.
            found = next(
                (a for a in (_annotated(p, xml_dir, item_id, tally) for p in queues[view]) if a is not None), None
            )
            if found is None:
                del queues[view]
            else:
                picked.append(found)
    if len(picked) < settings.frames_per_item:  # frame_rows words the error
        frame_rows(item_id, [p.path for p in picked], settings, where=photo_dir)
    return picked


def _frame_rows(item_id: str, picked: list[Photo], photo_dir: Path, settings: ScanSettings) -> list[dict]:
    details = [
        {
            "view": p.view,
            "food_box": p.food_box,
            "ref_object": REF_OBJECT if p.ref_box else "",
            "ref_box": p.ref_box,
            "plate_objects": PLATE_OBJECTS,
        }
        for p in picked
    ]
    return frame_rows(
        item_id, [p.path for p in picked], settings, where=photo_dir, sort=False, details=details, spread=False
    )


def _notes(
    tally: Tally, unphotographed: list[str], mixed_rows: int, views: list[str], cfg: Mapping, workbook: Path
) -> list[str]:
    notes = []
    if tally.mixed_photos:
        notes.append(
            f"{tally.mixed_photos} photo(s) of two foods (mix*, or two food boxes) left out; {mixed_rows} workbook row(s) of mixed plates unused"
        )
    if tally.unnamed_photos:
        notes.append(
            f"{len(tally.unnamed_photos)} photo(s) not named <food><NNN><T|S>(<k>) left out: {tally.unnamed_photos[:10]}"
        )
    if unphotographed:
        notes.append(
            f"{len(unphotographed)} workbook row(s) of {workbook} have no photos (views {views}), left out: {unphotographed[:10]}"
        )
    if tally.flagged:
        fate = (
            "kept, see the flag column"
            if cfg["include_flagged"]
            else "left out: dataset.ecustfd.include_flagged is false"
        )
        notes.append(
            f"{len(tally.flagged)} item(s) flagged for a density above {float(cfg['max_density_g_per_ml']):g} g/mL ({fate}): {tally.flagged}"
        )
    if tally.in_both:
        notes.append(
            f"{len(tally.in_both)} item(s) have photos in both test.txt and trainval.txt, put in test: {tally.in_both[:10]}"
        )
    if tally.in_neither:
        notes.append(
            f"{len(tally.in_neither)} item(s) have photos in neither test.txt nor trainval.txt, put in train: {tally.in_neither[:10]}"
        )
    if tally.without_xml or tally.without_coin:
        notes.append(
            f"{tally.without_xml} photo(s) without an annotation and {tally.without_coin} without a coin box: kept, no reference box"
        )
    if tally.clipped:
        notes.append(f"{tally.clipped} photo(s) with a box reaching past the photo's edge, cut to it")
    return notes
