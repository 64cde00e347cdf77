"""The canonical layout of one item: the files a staging job writes under ``data/{dataset}/{item}/``.

Every adapter's per-item job (synthfood's generator, the stagers of scans and photos) writes
these; the dataset step's sheets (:mod:`.dataset`) read them back. Kept apart from the sheets
so that a per-item job does not import pandas (0.3 s of a 4 s job).
"""

from __future__ import annotations

import math
import re
from dataclasses import dataclass
from typing import Mapping, Sequence

from .errors import ConfigError
from .io import number_or_nan

#: An item id (or an estimate's photo name): a path component and a Snakemake wildcard value.
ID_REGEX = r"[A-Za-z0-9][A-Za-z0-9_.-]*"
ID_PATTERN = re.compile(f"^{ID_REGEX}$")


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


def gate_paths(item: Mapping) -> list[str]:
    """Every file of one item that the gate reads. ``item`` holds ``item_id``, ``frame_ids``,
    ``photos`` (one per frame), optionally ``masks`` (one per frame) and ``gt_mesh``."""
    gt_mesh = item.get("gt_mesh")
    return [*item["photos"], *(item.get("masks") or ()), *([gt_mesh] if gt_mesh else [])]
