"""One food from two photos: the top photo and a side photo (``<name>.side.<ext>``), each scaled
by the coin in it, give coin_two_view's volume (:class:`baselines.TwoViewFit`), fitted on the
training items that have both views. Its figures on ECUSTFD, whose every food is shot from the
top and from the side, are in docs/datasets.md.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pandas as pd

from .baselines import TwoViewFit
from .estimate.given import Reference
from .extents import REFERENCE_FEATURES, reference_scaled_extents, view_means


@dataclass(frozen=True)
class TwoViewAnswer:
    volume_ml: float | None  # None: the two photos do not give one, ``reason`` says why
    reason: str = ""


def _extent(mask_png: str, reference: Reference | None, view: str) -> dict | None:
    """The coin-scaled extent of the food of one photo, as a row of the training photos' table."""
    if reference is None:
        return None
    frame = pd.DataFrame([{"item_id": "photo", "frame_id": view, "ref_object": reference.name, "ref_box": reference.box, "ref_size_m": reference.size_m}])
    extent = reference_scaled_extents(frame, {("photo", view): mask_png}).iloc[0]
    return {"item_id": "photo", "view": view, **{k: float(extent[k]) for k in REFERENCE_FEATURES}}


def two_view_volume(fit, category: str, top_mask: str, top_reference: Reference | None, side_mask: str, side_reference: Reference | None) -> TwoViewAnswer:
    """coin_two_view's volume of a food from its top and side photos' masks and coins."""
    missing = [view for view, ref in (("top", top_reference), ("side", side_reference)) if ref is None]
    if missing:
        return TwoViewAnswer(None, f"no coin in the {' and the '.join(missing)} photo: the top photo is estimated alone")
    rows = pd.DataFrame([_extent(top_mask, top_reference, "top"), _extent(side_mask, side_reference, "side")])
    table = view_means(rows)
    if not np.isfinite(table.to_numpy(dtype=float)).all():
        return TwoViewAnswer(None, "the food's extent could not be measured in both photos: the top photo is estimated alone")
    return TwoViewAnswer(float(fit.predict(table, [category])[0]))


def side_photo_volume(
    fit_json: dict, category: str, top_mask: str, top_reference: Reference | None, side_mask: str,
    side_reference: Reference | None, foods_in_photo: int = 1,
) -> tuple[TwoViewAnswer | None, list[str]]:
    """coin_two_view's answer for a photo with a side photo (None where it is not used), and the
    warnings that say why not: several foods on the top photo, no fit, or a coin missing."""
    if foods_in_photo > 1:
        return None, [f"the side photo is not used: the photo shows {foods_in_photo} foods"]
    if fit_json.get("model", "") is None:
        return None, [f"the side photo is not used: coin_two_view is not fitted ({fit_json['reason']})"]
    answer = two_view_volume(TwoViewFit.from_dict(fit_json), category, top_mask, top_reference, side_mask, side_reference)
    return answer, ([] if answer.volume_ml is not None else [f"the side photo is not used: {answer.reason}"])
