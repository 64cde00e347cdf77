"""Dataset planning and the item-sheet contract.

The *plan* (which items exist, their category and split, and which frames each
has) is computed from config alone, so every per-item job is known up front. The
*sheets* (``results/items.csv`` and ``results/frames.csv``) add
what only the generated data can tell: ground-truth volumes, photo paths and
camera intrinsics.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Iterable, Sequence

import pandas as pd

from .errors import ConfigError, InputError
from .layout import check_item_id
from .folds import split_by_counts
from .seeding import stable_seed

ITEM_COLUMNS = [
    "item_id",
    "category",
    "split",
    "gt_volume_ml",
    "gt_mesh",
    "food_code",
    "density_g_per_ml",  # the category's (config/foods.csv): what an estimate's mass uses
    "kcal_per_g",  # likewise the category's
    "gt_mass_g",  # the item's own: weighed where the dataset weighed it, else volume x density
    "gt_kcal",  # the item's own: gt_mass_g x its own kcal/g where the dataset gives one
    "flag",  # a dataset's own doubt about the item (e.g. an implausible density), kept, not dropped
    "dataset_split",  # the dataset's own split; ``split`` differs in a cross-dataset run
]
FRAME_COLUMNS = [
    "item_id",
    "frame_id",
    "photo",
    "mask",
    "plate_mask",
    "plate_diameter_m",
    "camera_distance_m",
    "elevation_deg",
    "azimuth_deg",
    "fx",
    "fy",
    "cx",
    "cy",
    "width",
    "height",
    "view",  # top / side where the dataset says
    "food_box",  # "x0,y0,x1,y1" in staged-photo pixels: the segmenter's prompt
    "ref_object",  # a name in config/reference_objects.csv, or empty
    "ref_box",  # "x0,y0,x1,y1" of the reference object in staged-photo pixels
    "ref_size_m",  # the reference object's known size (its table measure)
    "plate_object",  # the plate's name in config/reference_objects.csv where it is a known one, else empty
]
FRAME_PREFIX = "f"


def frame_ids(frames_per_item: int) -> list[str]:
    """Frame slot ids ``f00, f01, ...``; every item has the same slots."""
    if frames_per_item < 1:
        raise ConfigError(f"dataset.frames_per_item must be >= 1, got {frames_per_item}")
    return [f"{FRAME_PREFIX}{i:02d}" for i in range(frames_per_item)]


def stratified_split(
    item_ids: Sequence[str], categories: Sequence[str], seed: int, test_fraction: float
) -> list[str]:
    """Seeded split, stratified by category: each category with >= 2 items has both splits.

    Items are ordered by a hash of (seed, item id) within their category, so the
    split of an item does not depend on the order of the sheet and adding one item
    moves at most the items at the category's cut-off.
    """
    return split_by_counts(item_ids, categories, seed, lambda sizes: {c: _test_count(n, test_fraction) for c, n in sizes.items()})


def _test_count(n_items: int, test_fraction: float) -> int:
    """A category's test items: round(fraction x n), at least one and at most n - 1 where n >= 2."""
    return min(max(round(test_fraction * n_items), 1), n_items - 1) if n_items >= 2 else 0


def every_item_trains(items: pd.DataFrame) -> pd.DataFrame:
    """The item sheet with every item in the training split: what estimates fit on where the test
    split scores only the main job (``estimate.train_items: all``)."""
    return items.assign(split="train")


def frame_order(item_id: str, frames: Sequence[str], seed: int) -> list[str]:
    """A seeded permutation of an item's frames; its first frame is the item's primary frame.

    The primary frame is reconstructed first and is the one seeded frame per test
    item used by the headline metric (the paper samples one frame per test item).
    """
    return sorted(frames, key=lambda frame: (stable_seed(seed, "frame", item_id, frame), frame))


def primary_frame(item_id: str, frames: Sequence[str], seed: int) -> str:
    """The item's primary (headline) frame: the first of :func:`frame_order`. Among any of its
    reconstructed frames it is the same frame, since those are the first of that order."""
    return frame_order(item_id, frames, seed)[0]


def recon_frames(item_id: str, frames: Sequence[str], how_many: int | str, seed: int) -> list[str]:
    """Frames of an item that are reconstructed: ``"all"`` or the first N of :func:`frame_order`."""
    order = frame_order(item_id, frames, seed)
    if how_many == "all":
        return sorted(order)
    if not isinstance(how_many, int) or how_many < 1:
        raise ConfigError(f"reconstruct.frames must be 'all' or a positive integer, got {how_many!r}")
    return sorted(order[: min(how_many, len(order))])


def pairing_frame(item_id: str, frame: str, reconstructed: Sequence[str], seed: int) -> str:
    """The reconstructed frame whose renders pair with photo ``frame``: itself if reconstructed, else the primary."""
    if frame in reconstructed:
        return frame
    return primary_frame(item_id, reconstructed, seed)


@dataclass(frozen=True)
class SynthfoodPlan:
    """The embedded dataset's items, known from config before anything is generated."""

    items: pd.DataFrame  # item_id (index), category, split, index
    frames: list[str]


def plan_synthfood(
    categories: Iterable[str],
    items_per_category: int,
    frames_per_item: int,
    seed: int,
    test_fraction: float,
    item_counts: dict[str, int] | None = None,
) -> SynthfoodPlan:
    """Item ids ``<category>_<NNN>``; adding items to a category never changes existing ones.

    ``item_counts`` overrides ``items_per_category`` for the categories it names.
    """
    categories = list(categories)
    item_counts = dict(item_counts or {})
    unknown = sorted(set(item_counts) - set(categories))
    if unknown:
        raise ConfigError(f"dataset.synthfood.item_counts names categories that are not in the plan: {unknown}")
    counts = {category: item_counts.get(category, items_per_category) for category in categories}
    too_few = {category: n for category, n in counts.items() if n < 2}
    if too_few:
        raise ConfigError(
            f"dataset.synthfood: every category needs at least 2 items so it is in both splits; got {too_few}"
        )
    rows = [
        {"item_id": f"{category}_{index:03d}", "category": category, "index": index}
        for category in categories
        for index in range(counts[category])
    ]
    for row in rows:
        check_item_id(row["item_id"], source=f"dataset.synthfood.categories (category {row['category']!r})")
    items = pd.DataFrame(rows, columns=["item_id", "category", "index"])
    items["split"] = stratified_split(list(items.item_id), list(items.category), seed, test_fraction)
    return SynthfoodPlan(items=items.set_index("item_id", drop=False), frames=frame_ids(frames_per_item))


def build_frame_sheet(item_meta: dict[str, dict]) -> pd.DataFrame:
    """``results/frames.csv``: one row per item/frame from each item's generation metadata."""
    rows = []
    for item_id, meta in item_meta.items():
        for frame in meta["frames"]:
            rows.append({"item_id": item_id, **{k: frame.get(k) for k in FRAME_COLUMNS if k != "item_id"}})
    return pd.DataFrame(rows, columns=FRAME_COLUMNS)


# --------------------------------------------------------------------------- reading the sheets back


def item_frame_of(path: str) -> tuple[str, str]:
    """(item, frame) from a path laid out as ``.../{item}/{frame}.<ext>``."""
    p = Path(path)
    return p.parent.name, p.stem


def load_sheets(items_csv: str, frames_csv: str, recon_frames_setting, seed: int):
    """The item and frame sheets, with each frame's split, headline flag and pairing frame."""
    items = pd.read_csv(items_csv, dtype={"item_id": str, "food_code": str})
    frames = pd.read_csv(frames_csv, dtype={"item_id": str, "frame_id": str})
    items = items.set_index("item_id", drop=False)
    missing = sorted(set(frames.item_id) - set(items.index))
    if missing:
        raise InputError(f"{frames_csv} names items missing from {items_csv}: {missing[:5]}", path=frames_csv)
    all_frames = frames.groupby("item_id").frame_id.apply(list).to_dict()
    recon = {item: recon_frames(item, fr, recon_frames_setting, seed) for item, fr in all_frames.items()}
    primary = {item: primary_frame(item, fr, seed) for item, fr in all_frames.items()}
    frames["split"] = items.loc[frames.item_id, "split"].to_numpy()
    frames["category"] = items.loc[frames.item_id, "category"].to_numpy()
    frames["headline"] = [primary[i] == f for i, f in zip(frames.item_id, frames.frame_id)]
    frames["pair_frame"] = [pairing_frame(i, f, recon[i], seed) for i, f in zip(frames.item_id, frames.frame_id)]
    return items, frames
