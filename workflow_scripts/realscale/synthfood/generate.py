"""One synthfood item end to end: procedural mesh at true scale, then its photos.

Each item's randomness comes from ``rng_for(seed, "synthfood", item_id)``, so an
item is the same whatever else is in the dataset, and adding items never
changes the existing ones.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from typing import Callable, Mapping, Sequence

import numpy as np

from ..layout import ItemFiles, base_meta
from ..foods import load_foods
from ..io import read_json, write_json
from ..errors import ConfigError
from ..mesh import load_mesh, save_mesh, vertex_colours
from ..references import load_references
from ..seeding import rng_for
from .photo import VIEW_KINDS, PhotoSettings, render_item_photos, sample_frame_specs, spec_as_dict
from .sensor import SensorRanges
from .shapes import make_food_mesh


@dataclass(frozen=True)
class PhotoShoot:
    """What to photograph of an item: its frame ids, the ``dataset.synthfood.photo`` config, CPU
    threads, and the reference-object table (the coins' sizes)."""

    frame_ids: Sequence[str]
    photo_config: Mapping
    threads: int = 1
    references_table: str | None = None


def photo_settings(photo_config: Mapping, threads: int = 1, references_table: str | None = None) -> PhotoSettings:
    """PhotoSettings from the ``dataset.synthfood.photo`` config section.

    Keys added after the first release (views, coins, cards, sensor) may be absent: they then
    give the photos of before (oblique views, no coin, no card, the clean render).
    """
    base = PhotoSettings()
    views = dict(photo_config.get("views") or {"oblique": 1.0})
    unknown = sorted(set(views) - set(VIEW_KINDS))
    if unknown or not any(float(w) > 0 for w in views.values()):
        raise ConfigError(
            f"dataset.synthfood.photo.views = {views}: give a weight >= 0 to some of {list(VIEW_KINDS)}, "
            "at least one of them positive"
        )
    coins = photo_config.get("coins") or {}
    cards = photo_config.get("cards") or {}
    sensor = photo_config.get("sensor") or {}
    return replace(
        base,
        resolution=int(photo_config["resolution"]),
        aspect=str(photo_config.get("aspect", base.aspect)),
        samples=int(photo_config["samples"]),
        denoise=bool(photo_config["denoise"]),
        distance_range_m=tuple(float(v) for v in photo_config["distance_m"]),
        elevation_range_deg=tuple(float(v) for v in photo_config["elevation_deg"]),
        plate_diameter_range_m=tuple(float(v) for v in photo_config["plate_diameter_m"]),
        cutlery_probability=base.cutlery_probability if photo_config["cutlery"] else 0.0,
        plate_probability=float(photo_config.get("plate_probability", base.plate_probability)),
        view_mix=tuple((kind, float(views.get(kind, 0.0))) for kind in VIEW_KINDS),
        top_elevation_range_deg=tuple(float(v) for v in photo_config.get("top_elevation_deg", base.top_elevation_range_deg)),
        side_elevation_range_deg=tuple(float(v) for v in photo_config.get("side_elevation_deg", base.side_elevation_range_deg)),
        coin_probability=float(coins.get("probability", 0.0)),
        coins=_object_sizes("coins", coins, "disc", [], references_table),
        card_probability=float(cards.get("probability", 0.0)),
        cards=_object_sizes("cards", cards, "rectangle", ["card_id1"], references_table),
        sensor=SensorRanges(
            exposure=tuple(float(v) for v in sensor.get("exposure", SensorRanges.exposure)),
            white_balance=float(sensor.get("white_balance", SensorRanges.white_balance)),
            blur_sigma_px=tuple(float(v) for v in sensor.get("blur_sigma_px", SensorRanges.blur_sigma_px)),
            noise_sigma=tuple(float(v) for v in sensor.get("noise_sigma", SensorRanges.noise_sigma)),
            jpeg_quality=tuple(int(v) for v in sensor.get("jpeg_quality", SensorRanges.jpeg_quality)),
        )
        if sensor.get("enabled", False)
        else None,
        threads=threads,
    )


def _object_sizes(
    key: str, section: Mapping, shape: str, default_names: list[str], references_table: str | None
) -> tuple[tuple[str, float], ...]:
    """(name, size m) of each object of ``dataset.synthfood.photo.<key>`` (coins: discs, cards:
    rectangles); () when none is drawn."""
    names = list(section.get("objects", default_names))
    if float(section.get("probability", 0.0)) <= 0:
        return ()
    if not references_table:
        raise ConfigError(f"dataset.synthfood.photo.{key} needs the reference-object table (dataset.reference_objects)")
    table = load_references(references_table)
    wrong = [n for n in names if n not in table or table[n].shape != shape]
    if wrong or not names:
        raise ConfigError(
            f"dataset.synthfood.photo.{key}.objects = {names}: each must be a {shape} in {references_table} "
            f"(not found or not a {shape}: {wrong})"
        )
    return tuple((n, float(table[n].size_m)) for n in names)


def generate_item(
    item_id: str,
    category: str,
    foods_table: str,
    seed: int,
    shoot: PhotoShoot,
    files: ItemFiles,
    log: Callable[[str], None] = print,
) -> dict:
    """Write the item's mesh (metres, ``files.mesh``), photos, food and plate masks, and ``meta.json``."""
    spec = load_foods(foods_table)[category]
    food = make_food_mesh(spec, rng_for(seed, "synthfood", "shape", item_id))
    log(
        f"{item_id}: {category}, {food.volume_ml:.1f} mL, extents {np.round(food.extents_m * 100, 1).tolist()} cm"
    )
    frames = photograph(item_id, food.mesh, category, rng_for(seed, "synthfood", "frames", item_id), shoot, files, log)
    save_mesh(food.mesh, files.mesh)
    meta = {
        "item_id": item_id,
        "category": category,
        "mesh": str(files.mesh),
        "volume_ml": float(food.volume_ml),
        "size": float(food.size),
        "size_dim": spec.size_dim,
        "extents_m": np.asarray(food.extents_m).tolist(),
        "shape_params": food.params,
        "frames": frames,
    }
    write_json(files.meta, meta)
    return meta


def photograph(
    item_id: str,
    mesh,
    category: str,
    frames_rng: np.random.Generator,
    shoot: PhotoShoot,
    files: ItemFiles,
    log: Callable[[str], None] = print,
    colours: np.ndarray | None = None,
) -> list[dict]:
    """Photograph a mesh (metres, resting on z=0) on the table scene, one frame drawn from
    ``frames_rng`` per frame id; returns the ``frames`` entries of its meta.json. ``colours``
    (RGBA per vertex) paint it in place of its category's look."""
    settings = photo_settings(shoot.photo_config, shoot.threads, shoot.references_table)
    specs = sample_frame_specs(frames_rng, list(shoot.frame_ids), settings)
    records = render_item_photos(
        np.asarray(mesh.vertices),
        np.asarray(mesh.faces),
        category,
        specs,
        files.photos,
        files.masks,
        files.plate_masks,
        settings,
        log=log,
        item_id=item_id,
        colours=colours,
    )
    return frame_metas(records, specs, files)


def frame_metas(records, specs, files: ItemFiles) -> list[dict]:
    """The ``frames`` entries of an item's meta.json: files, plate size and camera of each photo."""
    return [
        {
            "frame_id": record["frame_id"],
            "photo": str(photo),
            "mask": str(mask),
            "plate_mask": str(plate),
            "plate_diameter_m": record["plate_diameter_m"],
            "camera_distance_m": record["distance_m"],
            "elevation_deg": record["elevation_deg"],
            "azimuth_deg": record["azimuth_deg"],
            **{k: record[k] for k in ("fx", "fy", "cx", "cy", "width", "height")},
            "view": record["view"],
            "ref_object": record["ref_object"],
            "ref_box": record["ref_box"],
            "scene": spec_as_dict(spec),
        }
        for record, spec, photo, mask, plate in zip(records, specs, files.photos, files.masks, files.plate_masks)
    ]


def photograph_mesh_item(
    dataset: str,
    item: Mapping,
    seed: int,
    shoot: PhotoShoot,
    files: ItemFiles,
    sidecar_path: str,
    log: Callable[[str], None] = print,
) -> dict:
    """meshes_csv: photograph the staged mesh on the synthfood table scene (plate, table, camera ranges
    from config), in its own colours where it has them (a texture or vertex colours), else its category's look."""
    mesh = load_mesh(files.mesh)
    frames = photograph(
        item["item_id"], mesh, str(item["category"]), rng_for(seed, dataset, "frames", item["item_id"]),
        shoot, files, log, colours=vertex_colours(mesh),
    )
    meta = {**base_meta(dataset, item), **read_json(sidecar_path), "mesh": str(files.mesh), "frames": frames}
    write_json(files.meta, meta)
    return meta
