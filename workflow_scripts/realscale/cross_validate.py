"""Cross-validation of a learned method over the training items: its held-out figure, by which
methods and settings are chosen before the test split is scored once, and the held-out photos
that calibrate an estimate's interval.

The folds are :func:`realscale.folds.training_item_folds`, which the baselines' CV deals alike
(``baselines.cross_validate_baseline``).
"""

from __future__ import annotations

import time
from dataclasses import replace
from typing import Callable, Mapping

import numpy as np
import pandas as pd

from .folds import training_item_folds
from .priors import fitted_priors
from .scale_model import adapted_to, check_feature_stats, predict_scale, scale_target, scaled_volumes
from .method_study import Study
from .train import train_config, train_scale_model, training_data, validation_holdout


def cross_validate(
    study: Study,
    method: str,
    train_cfg: Mapping,
    threads: int,
    folds: int,
    view_idx: np.ndarray,
    feature_stats: str = "train",
    seed: int = 0,
    log: Callable[[str], None] = print,
) -> pd.DataFrame:
    """Item-wise ``folds``-fold cross-validation of ``method`` and its settings on the training items.

    Each fold's items are held out: the priors, the validation hold-out and the fit see only
    the other folds, as a test item is never seen by train. The test split is never read,
    so settings can be chosen by this figure. ``seed`` is the workflow's (the study's), which
    draws pairwise_ref's prior folds as :func:`realscale.study.load_study` does; the train seed draws the CV
    folds, stratified by category (:func:`realscale.folds.stratified_folds`). Returns the
    held-out photos' predictions (``fold``, ``V_est_ml``, ``gt_volume_ml``, ...), one row per photo.
    """
    check_feature_stats(feature_stats)
    cfg = train_config(train_cfg, threads)
    cfg.validate()
    photos = study.photos
    is_train = (photos.split == "train").to_numpy()
    fold = training_item_folds(photos, folds, cfg.seed)
    parts = []
    for k in range(folds):
        held = fold == k
        fitted = photos.assign(split=np.where(is_train & ~held, "train", "held_out"))
        priors, prior_ml = fitted_priors(fitted, method, study.data.geom, seed)
        data = replace(study.data, target=scale_target(method, fitted, prior_ml))
        data = training_data(data, method, cfg, prior_ml)
        fit_idx, val_idx = validation_holdout(fitted, np.flatnonzero(is_train & ~held), cfg)
        started = time.perf_counter()
        model, _ = train_scale_model(data, fit_idx, method, cfg, log=lambda _: None, val_idx=val_idx, priors=priors)
        idx = np.flatnonzero(held)
        if feature_stats == "test":
            model = adapted_to(model, data, idx)
        v_hat, _ = predict_scale(model, data, idx, view_idx)
        rows = photos.iloc[idx]
        v_est = scaled_volumes(method, v_hat, rows.V_recon, None if prior_ml is None else prior_ml[idx])
        part = rows[["item_id", "frame_id", "category"]].assign(fold=k, V_est_ml=v_est, gt_volume_ml=rows.gt_volume_ml)
        ape = np.abs(part.V_est_ml - part.gt_volume_ml) / part.gt_volume_ml
        log(
            f"{method}: fold {k + 1}/{folds}, {rows.item_id.nunique()} held-out items: MAPE {100 * ape.mean():.1f}% "
            f"per photo ({time.perf_counter() - started:.0f} s)"
        )
        parts.append(part)
    return pd.concat(parts).reset_index(drop=True)

