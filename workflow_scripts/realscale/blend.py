"""The blended methods (``methods.BLEND_METHODS``): a learned method's and a reference-object
baseline's predictions, combined per photo as their geometric mean.

A photo that the baseline cannot predict (it shows no coin) keeps the learned estimate, so a
blend predicts every photo its learned part does. The table keeps both parts' volumes
(``V_learned_ml``, ``V_reference_ml``) and says which photos were blended.
"""

from __future__ import annotations

from typing import Callable

import numpy as np
import pandas as pd

from .errors import InputError
from .evaluate import load_predictions, write_predictions
from .methods import BLEND_METHODS

KEYS = ["item_id", "frame_id"]
#: The learned part's weight: equal, chosen on ECUSTFD trainval (docs/experiments.md, "The coin blend's weight").
WEIGHT = 0.5


def geometric_blend(v_learned, v_reference, weight: float = WEIGHT):
    """exp(w ln V_learned + (1 - w) ln V_reference): elementwise, for volumes > 0."""
    return np.exp(weight * np.log(v_learned) + (1.0 - weight) * np.log(v_reference))


def blend_predictions(learned: pd.DataFrame, reference: pd.DataFrame, weight: float = WEIGHT) -> pd.DataFrame:
    """Each learned row's V_est_ml, blended as exp(w ln V_learned + (1 - w) ln V_reference) where
    the reference predicts the same photo (finite and > 0); v_hat follows as V_est_ml / V_recon."""
    out = _blended(learned, reference, weight)
    out["v_hat"] = out["V_est_ml"].to_numpy() / out["V_recon"].to_numpy(dtype=float)
    return out


def _blended(learned: pd.DataFrame, reference: pd.DataFrame, weight: float) -> pd.DataFrame:
    """``learned`` with V_est_ml blended per photo, both parts' volumes and a ``blended`` flag."""
    if not 0.0 <= weight <= 1.0:
        raise InputError(f"blend weight must lie in [0, 1], got {weight}")
    duplicated = reference.duplicated(KEYS)
    if duplicated.any():
        first = reference[duplicated].iloc[0]
        raise InputError(f"reference predictions hold photo {first.item_id}/{first.frame_id} twice", item=first.item_id)
    ref = reference.set_index(KEYS)["V_est_ml"].astype(float)
    v_learned = learned["V_est_ml"].to_numpy(dtype=float)
    v_reference = ref.reindex(pd.MultiIndex.from_frame(learned[KEYS])).to_numpy()
    usable = np.isfinite(v_reference) & (v_reference > 0) & np.isfinite(v_learned) & (v_learned > 0)
    out = learned.copy()
    v_est = v_learned.copy()
    v_est[usable] = geometric_blend(v_learned[usable], v_reference[usable], weight)
    out["V_est_ml"] = v_est
    out["V_learned_ml"] = v_learned
    out["V_reference_ml"] = v_reference
    out["blended"] = usable
    return out


def blend_method(
    method: str, learned_csv: str, reference_csv: str, out_csv: str, log: Callable[[str], None] = print
) -> pd.DataFrame:
    """Write blend ``method``'s predictions table from its two parts' tables."""
    if method not in BLEND_METHODS:
        raise InputError(f"unknown blend {method!r}; known: {sorted(BLEND_METHODS)}")
    learned_name, reference_name = BLEND_METHODS[method]
    learned = load_predictions(learned_csv, learned_name, "", "")
    reference = load_predictions(reference_csv, reference_name, "", "")
    out = blend_predictions(learned, reference).drop(columns=["method", "encoder", "recon"])
    write_predictions(out_csv, out)
    head = out[out.headline]
    ape = np.abs(head.V_est_ml - head.gt_volume_ml) / head.gt_volume_ml
    log(
        f"{method}: {int(out.blended.sum())} of {len(out)} test photos blended with {reference_name} "
        f"(the others show no reference and keep {learned_name}); headline MAPE {100 * ape.mean():.1f}% "
        f"over {len(head)} items"
    )
    return out


def _fold_mismatches(a: pd.DataFrame, b: pd.DataFrame) -> pd.Index:
    """The items that two cross-validation tables (each with ``item_id`` and ``fold``) held out in different folds."""
    a_fold = a.groupby(a.item_id.astype(str)).fold.first()
    b_fold = b.groupby(b.item_id.astype(str)).fold.first()
    shared = a_fold.index.intersection(b_fold.index)
    return shared[a_fold.loc[shared].to_numpy() != b_fold.loc[shared].to_numpy()]


def blend_cv(method: str, learned: pd.DataFrame, reference: pd.DataFrame) -> pd.DataFrame:
    """Blend ``method``'s cross-validation predictions from its parts' (each with a ``fold``).

    Both parts must have held each item out in the same fold, so that every blended estimate is
    of an item that neither part was fitted on; folds dealt with different seeds are an error.
    A photo the reference does not predict keeps the learned estimate, as in the blend itself
    (the parts' tables read with string ``item_id`` and ``frame_id``).
    """
    learned_name, reference_name = BLEND_METHODS[method]
    differ = _fold_mismatches(learned, reference)
    if len(differ):
        raise InputError(
            f"{method}: {learned_name} and {reference_name} were cross-validated in different folds "
            f"({len(differ)} items differ, e.g. {differ[0]}); give both the same train.seed",
            item=str(differ[0]),
        )
    return _blended(learned, reference, WEIGHT)


def with_plate_part(predictions: pd.DataFrame, plate: pd.DataFrame, weight: float = WEIGHT) -> pd.DataFrame:
    """A blend's cross-validation ``predictions`` (:func:`blend_cv`) where each photo that no
    reference object scaled but the plate part predicts (``plate``: ``item_id``, ``frame_id``,
    ``V_plate_ml`` and ``fold``, from :mod:`realscale.plate_share`) is blended with it, as an
    estimate blends it; ``plate_blended`` flags those photos. Both must have held each item out
    in the same fold."""
    plate = plate.assign(item_id=plate.item_id.astype(str), frame_id=plate.frame_id.astype(str))
    differ = _fold_mismatches(predictions, plate)
    if len(differ):
        raise InputError(f"the plate part was cross-validated in other folds than the blend ({len(differ)} items differ, "
                         f"e.g. {differ[0]})", item=str(differ[0]))
    v_plate = plate.set_index(KEYS)["V_plate_ml"].astype(float).reindex(pd.MultiIndex.from_frame(predictions[KEYS].astype(str))).to_numpy()
    v_est = predictions["V_est_ml"].to_numpy(dtype=float)
    usable = ~predictions["blended"].to_numpy(dtype=bool) & np.isfinite(v_plate) & (v_plate > 0) & np.isfinite(v_est) & (v_est > 0)
    out = predictions.copy()
    out.loc[usable, "V_est_ml"] = geometric_blend(v_est[usable], v_plate[usable], weight)
    out["V_plate_ml"] = v_plate
    out["plate_blended"] = usable
    return out
