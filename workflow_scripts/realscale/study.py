"""The study table: what the Real-Scale Module reads for every usable item, in one file.

Per photo: f(x) and its mask cues (the photo's own, GEOM_CUE_NAMES, then its item's top and
side views, TWO_VIEW_CUE_NAMES). Per reconstructed frame: the render features f(r_i) and
V_recon. The train, predict and CV jobs each read this one file instead of a few files per
item, so the DAG has that many fewer inputs and the cues are measured once, not once a job.

:class:`Study` is what those jobs read from it (:func:`load_study`): the sheets' photos, each
paired with its item's reconstructed frame, as the Real-Scale Module's pairs.
"""

from __future__ import annotations

import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass, fields
from io import BytesIO
from pathlib import Path

import numpy as np
import pandas as pd

from .dataset import item_frame_of, load_sheets, recon_frames
from .errors import InputError
from .extents import TWO_VIEW_CUE_NAMES, two_view_cues
from .io import load_npy, read_json, write_bytes
from .references import GEOM_CUE_NAMES, geom_cues

#: Columns of StudyTable.cues: a photo's own cues, then its item's two views.
CUE_NAMES: tuple[str, ...] = GEOM_CUE_NAMES + TWO_VIEW_CUE_NAMES


@dataclass(frozen=True)
class StudyTable:
    """Arrays keyed by (item, frame): photos in the frame sheet's order, renders by item then frame."""

    photo_item: np.ndarray  # str (photos,)
    photo_frame: np.ndarray  # str (photos,)
    photo_feats: np.ndarray  # float32 (photos, d)
    cues: np.ndarray  # float32 (photos, len(CUE_NAMES))
    render_item: np.ndarray  # str (renders,)
    render_frame: np.ndarray  # str (renders,)
    render_feats: np.ndarray  # float32 (renders, m, d)
    v_recon: np.ndarray  # float64 (renders,)

    def photo_rows(self, keys: Sequence[tuple[str, str]], path: str | os.PathLike) -> np.ndarray:
        return _rows(self.photo_item, self.photo_frame, keys, "photo", path)

    def render_rows(self, keys: Sequence[tuple[str, str]], path: str | os.PathLike) -> np.ndarray:
        return _rows(self.render_item, self.render_frame, keys, "reconstruction", path)


def _rows(items: np.ndarray, frames: np.ndarray, keys, what: str, path) -> np.ndarray:
    index = {(str(i), str(f)): row for row, (i, f) in enumerate(zip(items, frames))}
    missing = [key for key in keys if key not in index]
    if missing:
        item, frame = missing[0]
        raise InputError(
            f"the study table {path} has no {what} row for this frame ({len(missing)} missing; "
            "was it written for other items?)",
            path=path, item=item, frame=frame,
        )
    return np.array([index[key] for key in keys], dtype=np.int64)


def write_study_table(path: str | os.PathLike, table: StudyTable) -> None:
    """Save ``table`` as an uncompressed .npz, atomically."""
    buffer = BytesIO()
    np.savez(buffer, **{f.name: getattr(table, f.name) for f in fields(StudyTable)})
    write_bytes(path, buffer.getbuffer())


def read_study_table(path: str | os.PathLike) -> StudyTable:
    path = Path(path)
    if not path.is_file():
        raise InputError(f"missing study table {path}", path=path)
    try:
        with np.load(path, allow_pickle=False) as arrays:
            return StudyTable(**{f.name: arrays[f.name] for f in fields(StudyTable)})
    except (ValueError, OSError, EOFError, KeyError) as exc:
        raise InputError(f"unreadable study table {path}: {exc}", path=path) from exc


# --------------------------------------------------------------------------- the study_table job


def gather_study(
    items_csv: str,
    frames_csv: str,
    photo_feature_paths: Sequence[str],
    render_feature_paths: Sequence[str],
    sidecar_paths: Sequence[str],
    mask_paths: Sequence[str],
    recon_frames_setting,
    seed: int,
) -> StudyTable:
    """Read every item's feature files, reconstruction sidecars and masks into one StudyTable,
    naming the item and the file of any that is missing or malformed."""
    _, frames = load_sheets(items_csv, frames_csv, recon_frames_setting, seed)
    # Every frame of an item, in the order of the rows of its photo feature file.
    item_frames = {item: sorted(group.frame_id) for item, group in frames.groupby("item_id")}
    photo_feats = _photo_features(frames, {Path(p).stem: p for p in photo_feature_paths}, item_frames)
    recon = {item: recon_frames(item, item_frames[item], recon_frames_setting, seed) for item in sorted(item_frames)}
    render_keys = [(item, frame) for item in recon for frame in recon[item]]
    render_feats = _render_features(recon, {Path(p).stem: p for p in render_feature_paths}, photo_feats.shape[1])
    sidecar = {item_frame_of(p): p for p in sidecar_paths}
    v_recon = [float(read_json(_need(sidecar, key, "reconstruction sidecar"))["V_recon"]) for key in render_keys]
    return StudyTable(
        photo_item=frames.item_id.to_numpy(dtype=str),
        photo_frame=frames.frame_id.to_numpy(dtype=str),
        photo_feats=photo_feats,
        cues=mask_cues(frames, {item_frame_of(p): p for p in mask_paths}),
        render_item=np.array([item for item, _ in render_keys], dtype=str),
        render_frame=np.array([frame for _, frame in render_keys], dtype=str),
        render_feats=render_feats,
        v_recon=np.array(v_recon, dtype=np.float64),
    )


def mask_cues(frames: pd.DataFrame, masks: Mapping[tuple[str, str], str]) -> np.ndarray:
    """float32 (len(frames), len(CUE_NAMES)): each photo's geom_cues, then its item's two_view_cues."""
    absent = [None] * len(frames)
    plate = frames.plate_mask.where(frames.plate_mask.notna(), None) if "plate_mask" in frames else absent
    ref_box = frames.ref_box if "ref_box" in frames else absent
    ref_size = frames.ref_size_m if "ref_size_m" in frames else absent
    # Only a known plate's size is a cue: a rendered plate's true size is hidden from the model.
    plate_size = absent
    if "plate_object" in frames:
        known_plate = frames.plate_object.fillna("").astype(str).str.strip() != ""
        plate_size = frames.plate_diameter_m.where(known_plate, None)
    own = np.stack(
        [
            geom_cues(_need(masks, (i, f), "mask"), pm, rb, rs, ps)
            for i, f, pm, rb, rs, ps in zip(frames.item_id, frames.frame_id, plate, ref_box, ref_size, plate_size)
        ]
    )
    return np.hstack([own, two_view_cues(frames, masks)]).astype(np.float32)


def _need(table: Mapping, key: tuple[str, str], what: str) -> str:
    if key not in table:
        raise InputError(f"no {what} for this frame (is it in the workflow's inputs?)", item=key[0], frame=key[1])
    return table[key]


def _photo_features(
    frames: pd.DataFrame, paths: Mapping[str, str], item_frames: Mapping[str, list[str]]
) -> np.ndarray:
    """f(x) of every frame row, from each item's ``(frames, d)`` file (rows in frame-id order)."""
    loaded: dict[str, np.ndarray] = {}
    for item in dict.fromkeys(frames.item_id):
        if item not in paths:
            raise InputError("no photo features for this item (is it in the workflow's inputs?)", item=item)
        loaded[item] = _load_features(paths[item], (len(item_frames[item]), None), item)
    # The width most files agree on is the right one: one bad file must be the one named.
    dim = _majority([array.shape[1] for array in loaded.values()])
    for item, array in loaded.items():
        if array.shape[1] != dim:
            raise InputError(
                f"photo features in {paths[item]} are {array.shape}, expected "
                f"({len(item_frames[item])}, {dim}) like the other items",
                path=paths[item], item=item,
            )
    rows = [loaded[i][item_frames[i].index(f)] for i, f in zip(frames.item_id, frames.frame_id)]
    return np.stack(rows).astype(np.float32)


def _render_features(recon: Mapping[str, list[str]], paths: Mapping[str, str], dim: int) -> np.ndarray:
    """Each item's (reconstructed frames, m, d) render file, stacked by item then frame."""
    loaded = {}
    for item, frames in recon.items():
        if item not in paths:
            raise InputError("no render features for this item (is it in the workflow's inputs?)", item=item)
        loaded[item] = _load_features(paths[item], (len(frames), None, None), item)
    n_views = _majority([array.shape[1] for array in loaded.values()])
    for item, array in loaded.items():
        if array.shape[1:] != (n_views, dim):
            raise InputError(
                f"render features in {paths[item]} are {array.shape}, expected "
                f"({len(recon[item])}, {n_views}, {dim}) like the other items",
                path=paths[item], item=item,
            )
    return np.concatenate([loaded[item] for item in recon]).astype(np.float32)


def _load_features(path: str, shape: tuple[int | None, ...], item: str) -> np.ndarray:
    try:
        return load_npy(path, shape)
    except InputError as exc:
        raise exc.for_item(item, None) from None


def _majority(values: list):
    """The most common value (the first seen on a tie)."""
    counts: dict = {}
    for value in values:
        counts[value] = counts.get(value, 0) + 1
    return max(counts, key=counts.get)
