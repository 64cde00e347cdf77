"""The finders' own synthfood photos: larger frames, with coins, cards and bare tables.

The main job's photos are sized for its budget: 224 pixels wide, where a coin is a few pixels
across, and every food lies on a plate. The finders of a bare photo need more than that: coins
and cards large enough to learn, and tables without a plate to learn what is not one. So the
estimates (never the main job) photograph a few synthfood items of their own (``find.shoot``),
with the run's scene settings and ``find.shoot.photo`` on top, and the coin, card and plate
finders train on them beside the run's training photos.
"""

from __future__ import annotations

from typing import Mapping, Sequence

import pandas as pd

from ..io import read_json

#: Shoot items are named ``shoot_<category>_<k>``, apart from any dataset's items.
PREFIX = "shoot_"


def shoot_items(categories: Sequence[str], count: int) -> dict[str, str]:
    """``{item_id: category}`` of ``count`` items, over ``categories`` in turn."""
    if count and not categories:
        raise ValueError("find.shoot needs the run's synthfood categories (dataset.synthfood.categories)")
    return {f"{PREFIX}{categories[i % len(categories)]}_{i // len(categories):02d}": categories[i % len(categories)] for i in range(count)}


def merged(base: Mapping, overrides: Mapping) -> dict:
    """``base`` with ``overrides`` on top, nested mappings merged key by key."""
    out = dict(base)
    for key, value in overrides.items():
        out[key] = merged(out[key], value) if isinstance(value, Mapping) and isinstance(out.get(key), Mapping) else value
    return out


def shoot_frames(meta_paths: Sequence[str]) -> pd.DataFrame:
    """One row per photo of the shoot's items (the columns the finders' fits read), from their meta.json."""
    rows = []
    for path in meta_paths:
        meta = read_json(path, "shoot item")
        for frame in meta["frames"]:
            rows.append({
                "item_id": meta["item_id"], "frame_id": frame["frame_id"], "category": meta["category"],
                **{key: frame.get(key, "") for key in ("photo", "mask", "plate_mask", "ref_object", "ref_box")},
            })
    return pd.DataFrame(rows, columns=["item_id", "frame_id", "category", "photo", "mask", "plate_mask", "ref_object", "ref_box"])


def with_shoot(frames: pd.DataFrame, meta_paths: Sequence[str]) -> pd.DataFrame:
    """The run's training ``frames`` and the shoot's photos, in one sheet."""
    if not meta_paths:
        return frames
    return pd.concat([frames, shoot_frames(meta_paths)], ignore_index=True)
