"""The embedded synthfood dataset as an adapter: items planned from config, photographed by the workflow.

Nothing is on disk before the run: the scan is the plan (:func:`realscale.dataset.plan_synthfood`),
item ids ``<category>_<NNN>`` with a seeded, stratified split, and rule ``synthfood_item``
generates each item's mesh and photos into the canonical layout that the other adapters stage.
"""

from __future__ import annotations

from typing import Callable, Mapping

from ..dataset import plan_synthfood
from ..errors import ConfigError
from ..foods import generated_categories, load_foods
from .base import DatasetScan, ScanSettings, Skips, finish_scan, item_row, unphotographed_frame_rows

#: What this dataset has (adapters.ABILITY_NAMES): its meshes are generated and its photos rendered on plates.
ABILITIES = frozenset({"mesh", "plates"})


def planned_categories(cfg: Mapping) -> list[str]:
    """``cfg["categories"]`` ("all": every category of the foods table with a generator), checked."""
    made = generated_categories(load_foods(cfg["foods_table"]))
    wanted = cfg["categories"]
    if wanted == "all":
        return made
    unknown = [c for c in wanted if c not in made]
    if unknown:
        raise ConfigError(
            f"config dataset.synthfood.categories: unknown categories {unknown}; "
            f"{cfg['foods_table']} has generators for {sorted(made)}"
        )
    return list(wanted)


def scan(cfg: Mapping, settings: ScanSettings, log: Callable[[str], None] = print) -> DatasetScan:
    """The planned items (category, split; the volume comes with the generated mesh) and their frame slots."""
    plan = plan_synthfood(
        planned_categories(cfg),
        cfg["items_per_category"],
        settings.frames_per_item,
        settings.seed,
        settings.test_fraction,
        cfg["item_counts"],
    )
    ids, categories = list(plan.items.item_id), list(plan.items.category)
    items = [item_row(item, category, has_plate=True) for item, category in zip(ids, categories)]
    frames = [row for item in ids for row in unphotographed_frame_rows(item, settings)]
    return finish_scan(
        "synthfood", items, frames, Skips(settings.skip_invalid, log), settings, splits=dict(zip(ids, plan.items.split))
    )
