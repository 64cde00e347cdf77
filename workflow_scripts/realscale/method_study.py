"""One method's study: the study table's photos of the sheets, each paired with its item's
reconstructed frame, as the Real-Scale Module's pairs, targets, cues and priors.

The train, predict and CV jobs read it (:func:`study_of_job`); the study_table job, which writes
the table (:mod:`.study`), needs none of the model's code.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .dataset import load_sheets, recon_frames
from .errors import InputError
from .methods import TWO_VIEW_METHODS
from .priors import fitted_priors
from .references import GEOM_CUE_NAMES
from .scale_model import PairData, scale_target, uses_geom
from .study import CUE_NAMES, read_study_table


@dataclass
class Study:
    """Every photo of the dataset with its pairing, ready for the Real-Scale Module."""

    photos: pd.DataFrame  # one row per photo: item_id, frame_id, category, split, headline, pair_frame, V_recon, gt_volume_ml
    data: object  # scale_model.PairData
    priors: object = None  # CategoryPriors or ReferencePriors of the train rows (prior-relative methods only)
    prior_ml: np.ndarray | None = None  # V_prior per photo row for training (out of fold for pairwise_ref's train rows)

    def index(self, split: str, headline_only: bool = False) -> np.ndarray:
        rows = self.photos.split == split
        if headline_only:
            rows &= self.photos.headline
        return np.flatnonzero(rows.to_numpy())


def load_study(
    table_path: str,
    items_csv: str,
    frames_csv: str,
    recon_frames_setting,
    seed: int,
    method: str,
    split: str | None = None,
) -> Study:
    """The study table's rows for the sheets' photos, each paired with its item's reconstructed frame.

    ``split`` keeps only that split's photos (prediction needs no training rows).
    """
    items, frames = load_sheets(items_csv, frames_csv, recon_frames_setting, seed)
    if split is not None:
        frames = frames[frames.split == split].reset_index(drop=True)
    table = read_study_table(table_path)
    photo_rows = table.photo_rows(list(zip(frames.item_id, frames.frame_id)), table_path)
    # Every reconstructed frame of the photos' items, item by item, as the table stores them.
    item_frames = {item: sorted(group.frame_id) for item, group in frames.groupby("item_id")}
    render_keys = [
        (item, frame)
        for item in sorted(item_frames)
        for frame in recon_frames(item, item_frames[item], recon_frames_setting, seed)
    ]
    render_rows = table.render_rows(render_keys, table_path)
    render_row = {key: row for row, key in enumerate(render_keys)}
    pairs = list(zip(frames.item_id, frames.pair_frame))
    for item, frame in pairs:
        if (item, frame) not in render_row:
            raise InputError("no render features for this frame's pair (is it in the workflow's inputs?)", item=item, frame=frame)
    v_recon = dict(zip(render_keys, table.v_recon[render_rows]))
    frames["V_recon"] = [float(v_recon[key]) for key in pairs]
    frames["gt_volume_ml"] = items.loc[frames.item_id, "gt_volume_ml"].to_numpy(dtype=float)
    geom = None
    if uses_geom(method):
        width = len(CUE_NAMES) if method in TWO_VIEW_METHODS else len(GEOM_CUE_NAMES)
        geom = table.cues[photo_rows, :width]
    # Relative to priors fitted on the train rows; NaN where there are none (a test-only study,
    # whose predictions use the priors stored in the model).
    priors, prior_ml = fitted_priors(frames, method, geom, seed)
    data = PairData(
        photo_feats=table.photo_feats[photo_rows].astype(np.float32),
        render_feats=table.render_feats[render_rows].astype(np.float32),
        photo_render=np.array([render_row[key] for key in pairs], dtype=np.int64),
        target=scale_target(method, frames, prior_ml),
        geom=None if geom is None else geom.astype(np.float32),
    )
    return Study(photos=frames.reset_index(drop=True), data=data, priors=priors, prior_ml=prior_ml)


def study_of_job(inputs, params, method: str) -> Study:
    """:func:`load_study` on a train, predict or CV job's named inputs (``study``,
    ``item_sheet``, ``frame_sheet``) and params (``recon_frames``, ``seed``, optional ``split``)."""
    return load_study(
        inputs.study,
        inputs.item_sheet,
        inputs.frame_sheet,
        params.recon_frames,
        params.seed,
        method,
        split=params.get("split"),
    )
