"""The canonical layout of one item: the files a staging job writes under ``data/{dataset}/{item}/``.

Every adapter's per-item job (synthfood's generator, the stagers of scans and photos) writes
these; the dataset step's sheets (:mod:`.dataset`) read them back. Kept apart from the sheets
so that a per-item job does not import pandas (0.3 s of a 4 s job).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Sequence

from .errors import ConfigError
from .io import number_or_nan

#: An item id (or an estimate's photo name): a path component and a Snakemake wildcard value.
ID_REGEX = r"[A-Za-z0-9][A-Za-z0-9_.-]*"
ID_PATTERN = re.compile(f"^{ID_REGEX}$")


#: A photo's k-th food (k >= 2, largest first) is estimated as the unit ``<photo>~<k>``; its
#: first is the unit ``<photo>``. Photo names never hold the mark (:func:`check_item_id`).
UNIT_MARK = "~"
UNIT_REGEX = rf"{ID_REGEX}(?:{UNIT_MARK}[0-9]+)?"


def food_unit(photo: str, index: int) -> str:
    """The estimate unit of ``photo``'s ``index``-th food (1-based)."""
    return photo if index == 1 else f"{photo}{UNIT_MARK}{index}"


def unit_parts(unit: str) -> tuple[str, int]:
    """``(photo, index)`` of an estimate unit: ``"lunch~2"`` -> ``("lunch", 2)``, ``"lunch"`` -> ``("lunch", 1)``."""
    photo, mark, index = unit.partition(UNIT_MARK)
    if not mark:
        return unit, 1
    if not index.isdigit() or int(index) < 2:
        raise ValueError(f"estimate {unit!r}: after {UNIT_MARK!r} comes the food's number, 2 or more")
    return photo, int(index)


@dataclass(frozen=True)
class ItemFiles:
    """One item's files in the canonical layout ``data/{dataset}/{item}/`` that a staging job writes.

    ``photos``, ``masks`` and ``plate_masks`` have one path per frame, in frame order
    (``plate_masks`` is empty for datasets that bring their own photos); ``mesh`` is the
    item's ground-truth mesh in the layout, where it has one.
    """

    meta: str
    photos: Sequence[str]
    masks: Sequence[str]
    plate_masks: Sequence[str] = ()
    mesh: str | None = None

    @classmethod
    def of(cls, named, mesh: str | None = None) -> ItemFiles:
        """From a job's named outputs (``meta``, ``photos``, ``masks``, optionally ``plate_masks``)."""
        plates = getattr(named, "plate_masks", ())
        return cls(
            str(named.meta), [str(p) for p in named.photos], [str(p) for p in named.masks], [str(p) for p in plates],
            None if mesh is None else str(mesh),
        )


def check_item_id(item_id: str, source: str = "the item sheet") -> str:
    """Refuse ids that cannot be a path component or a Snakemake wildcard value."""
    if not ID_PATTERN.match(item_id):
        raise ConfigError(
            f"item id {item_id!r} in {source} is not supported: use letters, digits, '_', '-' or '.' "
            "(no spaces, slashes or other characters), starting with a letter or digit"
        )
    return item_id


def base_meta(dataset: str, item: dict) -> dict:
    """The fields of a staged item's meta.json that come from its scan row (volume None when unknown)."""
    volume = number_or_nan(item["gt_volume_ml"])
    return {
        "item_id": item["item_id"],
        "category": item["category"],
        "dataset": dataset,
        "mesh": "",
        "volume_ml": volume if math.isfinite(volume) else None,
        "source_mesh": item.get("source_mesh", ""),
    }
