"""A food's size from the plate it lies on, for a photo without a coin or a card.

The part scales the food's share of its plate, seen from above, to the power
1.5, by a correction per category and view fitted on the training photos, as ``coin_prior``
scales the coin-scaled area (:class:`realscale.priors.ReferencePriors`). The training photos'
plates set the size that a plate is taken to have: synthfood's are 0.18-0.31 m across, so a
real plate that is smaller than theirs makes the food come out larger. An estimate blends it
with its model's volume in log space where it finds no reference object
(docs/experiments.md#a-plate-as-the-scale-where-no-coin-is-found).
"""

from __future__ import annotations

from typing import Mapping

import numpy as np
import pandas as pd

from .dataset import item_frame_of, load_sheets
from .extents import view_of
from .folds import training_item_folds
from .io import load_image, write_csv, write_json
from .priors import ReferencePriors

#: The answer's ``parts`` key of this part, and the views it reads. From the side a plate is a
#: thin ellipse behind the food; at an angle the food's side fills much of its share, and on
#: ECUSTFD's trainval photos the part came out 3.9 times too large there (4 photos).
PART = "plate_share"
VIEWS = ("top",)


def share_metric(food: np.ndarray, plate: np.ndarray) -> float:
    """(the food's pixels over those of the plate and the food together)^1.5; NaN where either
    is empty. ``plate`` may leave out what the food covers, or not."""
    food, plate = np.asarray(food, bool), np.asarray(plate, bool)
    if not food.any() or not plate.any():
        return float("nan")
    return float((food.sum() / (food | plate).sum()) ** 1.5)


def frame_metrics(frames: pd.DataFrame, mask_paths: Mapping[tuple[str, str], str]) -> np.ndarray:
    """:func:`share_metric` of each frame (``item_id``, ``frame_id``, ``plate_mask``, ``view``)
    with its food mask from ``mask_paths``; NaN for a frame seen from the side, without a plate,
    or without a food mask (an item left out of the run)."""
    out = np.full(len(frames), np.nan)
    for i, row in enumerate(frames.itertuples(index=False)):
        plate_path = str(getattr(row, "plate_mask", "") or "")
        food_path = mask_paths.get((str(row.item_id), str(row.frame_id)))
        if str(row.view) not in VIEWS or plate_path in ("", "nan") or food_path is None:
            continue
        food = load_image(food_path, mode="L") > 127
        out[i] = share_metric(food, load_image(plate_path, mode="L") > 127)
    return out


def fit_plate_share(frames: pd.DataFrame, metrics: np.ndarray, volumes: Mapping[str, float],
                    family_of: Mapping[str, str] | None = None) -> ReferencePriors:
    """The corrections, fitted on ``frames`` (``item_id``, ``category``, ``view``) with their
    :func:`frame_metrics` and each item's true volume (mL) in ``volumes``."""
    return ReferencePriors.from_photos(
        frames["category"], frames["view"], metrics, frames["item_id"].astype(str).map(volumes), frames["item_id"],
        family_of=family_of,
    )


def held_out_volumes(frames: pd.DataFrame, metrics: np.ndarray, volumes: Mapping[str, float], folds: Mapping[str, int],
                     family_of: Mapping[str, str] | None = None) -> pd.DataFrame:
    """Each frame's part (``V_plate_ml``, NaN where it has none) from the corrections fitted on the
    other folds' items (``folds``: item -> fold), beside ``item_id`` and ``frame_id``."""
    items = frames["item_id"].astype(str).to_numpy()
    fold = np.array([folds[item] for item in items])
    out = np.full(len(frames), np.nan)
    for k in np.unique(fold):
        train, test = fold != k, fold == k
        fit = fit_plate_share(frames[train], metrics[train], volumes, family_of)
        out[test] = fit.lookup(frames["category"][test], frames["view"][test], metrics[test])
    out[~np.isfinite(metrics)] = np.nan
    return pd.DataFrame({"item_id": items, "frame_id": frames["frame_id"].astype(str).to_numpy(), "V_plate_ml": out})


def write_plate_share(items_csv: str, frames_csv: str, mask_paths, folds: int, fold_seed: int, out_json: str, out_csv: str,
                      seed: int = 0, recon_frames_setting="all", family_of: Mapping[str, str] | None = None,
                      log=print) -> ReferencePriors:
    """The corrections fitted on the training photos (``out_json``, as ``coin_prior``'s fit) and
    each training photo's part held out in the learned model's ``folds`` item folds, dealt with
    ``fold_seed`` (``out_csv``: the interval of an estimate that blends it is calibrated on these)."""
    items, frames = load_sheets(items_csv, frames_csv, recon_frames_setting, seed)
    train = frames[frames["split"] == "train"].reset_index(drop=True)
    train["view"] = view_of(train)  # "" where the sheet names none: no part
    metrics = frame_metrics(train, {item_frame_of(p): p for p in mask_paths})
    volumes = items["gt_volume_ml"].astype(float).to_dict()
    fit = fit_plate_share(train, metrics, volumes, family_of)
    seen = int(np.isfinite(metrics).sum())
    write_json(out_json, {"method": PART, "priors": fit.to_dict(), "training_photos": seen, "categories": sorted(fit.by_category)})
    # the learned model's cross-validation folds, so that the two parts blend per fold
    fold_of = dict(zip(train["item_id"].astype(str), training_item_folds(train, folds, fold_seed).astype(int)))
    held = held_out_volumes(train, metrics, volumes, fold_of, family_of)
    write_csv(out_csv, held.assign(category=train["category"].to_numpy(), fold=train["item_id"].map(fold_of).to_numpy(),
                                   gt_volume_ml=train["item_id"].map(volumes).to_numpy()))
    log(f"{PART}: fitted on {seen} training photos with a plate seen from above, "
        f"{len(fit.by_category)} categories; held out in {folds} item folds")
    return fit
