"""The predict step: a trained Real-Scale Module's predictions for every test photo, and the
real-scale meshes (each test item's reconstruction scaled by the cube root of its v_hat).
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import pandas as pd

from .cues import with_prior_cue
from .errors import InputError
from .evaluate import write_predictions
from .priors import prior_volumes
from .scale_model import (
    predicts_volume,
    adapted_to,
    check_feature_stats,
    load_model,
    predict_scale,
    scaled_volumes,
    uses_prior,
)
from .method_study import Study


def predict_method(
    study: Study,
    model_path: str,
    view_idx: np.ndarray,
    out_csv: str,
    log: Callable[[str], None] = print,
    feature_stats: str = "train",
) -> pd.DataFrame:
    """Predict every test photo (the headline frame is flagged) and write the predictions table.

    V_est_ml is v_hat x V_recon, v_hat itself for ``image_direct``, and v_hat x V_prior for
    the prior-relative methods, whose table gains a ``V_prior`` column: from the priors stored
    in the model at training (never the study's own volumes). With ``feature_stats="test"`` the
    image features are standardized with the test photos' own statistics (``adapted_to``).
    """
    check_feature_stats(feature_stats)
    model = load_model(model_path)
    test_idx = study.index("test")
    if test_idx.size == 0:
        raise InputError("no test photos to predict")
    data = study.data
    if feature_stats == "test":
        model = adapted_to(model, data, test_idx)
        log(f"{model.method}: image features standardized with the {len(test_idx)} test photos' own statistics")
    if uses_prior(model.method):
        prior_ml = prior_volumes(model.priors, study.photos, study.data.geom)
        data = with_prior_cue(data, prior_ml)
    v_hat, v_std = predict_scale(model, data, test_idx, view_idx)
    rows = study.photos.iloc[test_idx]
    direct = predicts_volume(model.method)
    v_recon = np.full(len(rows), np.nan) if direct else rows.V_recon.to_numpy(dtype=float)
    v_prior = prior_ml[test_idx] if uses_prior(model.method) else None
    v_est = scaled_volumes(model.method, v_hat, v_recon, v_prior)
    predictions = pd.DataFrame(
        {
            "item_id": rows.item_id.to_numpy(),
            "frame_id": rows.frame_id.to_numpy(),
            "category": rows.category.to_numpy(),
            "v_hat": v_hat,
            "v_std": v_std,
            "V_recon": v_recon,
            "V_est_ml": v_est,
            "gt_volume_ml": rows.gt_volume_ml.to_numpy(dtype=float),
            "headline": rows.headline.to_numpy(),
            "pair_frame": rows.pair_frame.to_numpy(),
        }
    )
    if uses_prior(model.method):
        predictions["V_prior"] = v_prior
    write_predictions(out_csv, predictions)
    head = predictions[predictions.headline]
    ape = np.abs(head.V_est_ml - head.gt_volume_ml) / head.gt_volume_ml
    log(f"{model.method}: {len(head)} test items, headline MAPE {100 * ape.mean():.1f}% over m = {len(view_idx)} views")
    return predictions
