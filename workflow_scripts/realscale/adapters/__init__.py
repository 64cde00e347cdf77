"""Dataset adapters: a layout on disk -> the items and frames the workflow builds its sheets from.

``scan(name, cfg, settings)`` is cheap (listings, a workbook or a CSV) and returns a
:class:`DatasetScan` with source paths; ``measure(name, item, cfg)`` does one item's mesh
work (units, closing, volume). The embedded ``synthfood`` is one of them: its scan is the plan
from config, and the workflow photographs its items.
"""

from __future__ import annotations

from typing import Callable, Mapping

import pandas as pd

from ..errors import ConfigError, InputError
from ..methods import PLATE_METHODS
from . import ecustfd, meshes_csv, metafood3d, omniobject3d, photos_csv, synthfood
from .base import SOURCE_FRAME_COLUMNS, SOURCE_ITEM_COLUMNS, DatasetScan, MeasuredMesh, ScanSettings, Skips

#: The adapters by name: a new dataset is a module with ``scan`` and ``ABILITIES`` (and
#: ``measure`` where it has meshes), its line here, and its section of config/schema.yaml.
#: Imported by name, not discovered, so that the rules' code digests follow them.
_ADAPTERS = {
    "synthfood": synthfood,
    "metafood3d": metafood3d,
    "omniobject3d": omniobject3d,
    "meshes_csv": meshes_csv,
    "photos_csv": photos_csv,
    "ecustfd": ecustfd,
}
#: What an adapter module declares in ABILITIES: "mesh", a ground-truth mesh per item (the oracle
#: reconstructor needs one), and "plates", a plate mask per photo (the plate-prior methods).
ABILITY_NAMES = ("mesh", "plates")

__all__ = [
    "SOURCE_FRAME_COLUMNS",
    "SOURCE_ITEM_COLUMNS",
    "DatasetScan",
    "MeasuredMesh",
    "ScanSettings",
    "available_adapters",
    "check_reconstructors",
    "combine_datasets",
    "has",
    "methods_for",
    "params_safe",
    "measure",
    "measure_all",
    "scan",
]


def available_adapters() -> list[str]:
    """The adapters' names: the embedded synthfood first, then the others by name."""
    return sorted(_ADAPTERS, key=lambda name: (name != "synthfood", name))


def _module(name: str):
    try:
        return _ADAPTERS[name]
    except KeyError:
        raise ConfigError(f"unknown dataset adapter {name!r}; available: {available_adapters()}") from None


def has(name: str, ability: str) -> bool:
    """Whether dataset ``name`` has ``ability`` (:data:`ABILITY_NAMES`)."""
    return ability in _module(name).ABILITIES


def scan(name: str, cfg: Mapping, settings: ScanSettings, log: Callable[[str], None] = print) -> DatasetScan:
    """Items and frames of dataset ``name`` from its config section ``cfg`` (``dataset.<name>``)."""
    return _module(name).scan(cfg, settings, log)


def measure(name: str, item: Mapping, cfg: Mapping, log: Callable[[str], None] = print) -> MeasuredMesh:
    """One item's ground-truth mesh in metres, closed, and its volume in mL."""
    module = _module(name)
    if not hasattr(module, "measure"):
        raise InputError(f"dataset {name} has no ground-truth meshes", item=item.get("item_id"))
    return module.measure(item, cfg, log)


def measure_all(found: DatasetScan, cfg: Mapping, skip_invalid: bool = False, log: Callable[[str], None] = print) -> pd.DataFrame:
    """The scan's items with measured ``gt_volume_ml``, ``mesh_volume_ml`` and ``mesh_repair`` (for small sets, tests)."""
    skips = Skips(skip_invalid, log)
    rows = []
    for item in found.items.to_dict("records"):
        if not item["source_mesh"]:
            rows.append({**item, "mesh_volume_ml": float("nan"), "mesh_repair": ""})
            continue
        try:
            measured = measure(found.name, item, cfg, log)
        except InputError as exc:
            skips.add(exc if exc.item else exc.for_item(item["item_id"]))
            continue
        rows.append(
            {
                **item,
                "gt_volume_ml": measured.volume_ml,
                "mesh_volume_ml": measured.notes.get("mesh_volume_ml", measured.volume_ml),
                "mesh_repair": measured.repair,
                **{k: v for k, v in measured.notes.items() if k != "mesh_volume_ml"},
            }
        )
    if skips.records:
        log(f"{len(skips.records)} item(s) skipped while measuring meshes")
    return pd.DataFrame(rows)


def combine_datasets(parts: Mapping[str, pd.DataFrame], train: str, test: str) -> pd.DataFrame:
    """One item table (``item_id``, ``category``, ``split``, ``dataset``) from each dataset's items.

    With one dataset its own split stands; with two, every item of ``train`` trains and every
    item of ``test`` is tested. ``dataset_split`` keeps each dataset's own split either way, so a
    cross-dataset run can still be scored on, say, ECUSTFD's own test items. An item id in both
    datasets is refused (ids are paths).
    """
    tables = []
    for name in dict.fromkeys([train, test]):
        table = parts[name].copy()
        table["dataset"] = name
        table["dataset_split"] = table["split"]
        if train != test:
            table["split"] = "train" if name == train else "test"
        tables.append(table.reset_index(drop=True))
    combined = pd.concat(tables, ignore_index=True)
    clash = sorted(combined.item_id[combined.item_id.duplicated()].unique())
    if clash:
        raise ConfigError(
            f"item ids {clash[:10]} occur in both dataset.train_dataset ({train}) and dataset.test_dataset "
            f"({test}); ids must be unique across the two (rename one dataset's items)"
        )
    return combined.set_index("item_id", drop=False)


def methods_for(datasets: list[str], methods: list[str]) -> tuple[list[str], list[str]]:
    """The methods that can run on these datasets, and a note for each one left out."""
    without = [d for d in datasets if not has(d, "plates")]
    if not without:
        return list(methods), []
    left_out = [m for m in methods if m in PLATE_METHODS]
    notes = [f"{m} left out: dataset {', '.join(without)} has no plate in its photos" for m in left_out]
    return [m for m in methods if m not in PLATE_METHODS], notes


def check_reconstructors(datasets: list[str], recons: list[str]) -> None:
    """Refuse the oracle when a dataset has no ground-truth mesh (before any job runs)."""
    meshless = [d for d in datasets if not has(d, "mesh")]
    if meshless and "oracle" in recons:
        raise ConfigError(
            f"reconstructor oracle needs ground-truth meshes, which dataset {', '.join(meshless)} does not have: "
            f"use reconstruct.method {photos_csv.RECONSTRUCTORS} and leave oracle out of evaluate.extra_recons"
        )


def params_safe(record: Mapping) -> dict:
    """A table row as plain values for Snakemake params (NaN -> None, numpy scalars -> Python)."""
    out = {}
    for key, value in record.items():
        if hasattr(value, "item"):
            value = value.item()
        if isinstance(value, float) and value != value:
            value = None
        out[key] = value
    return out
