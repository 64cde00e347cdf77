"""One food from two photos: the top photo and a side photo (``<name>.side.<ext>``), each scaled
by the coin in it, give a two-photo baseline's volume: coin_fill's (:class:`fill.FillFit`, the
default) or coin_two_view's (:class:`baselines.TwoViewFit`), fitted on the training items that
have both views. With ``estimate.two_photo.method: pairwise_two_view_coin`` coin_two_view's
volume is blended with pairwise_two_view's, the learned model that reads the two photos'
coin-scaled extents beside the top photo's features. Their figures on ECUSTFD, whose every food
is shot from the top and from the side, are in docs/datasets.md.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import numpy as np
import pandas as pd

from .baselines import TwoViewFit
from .blend import geometric_blend
from .estimate.given import Reference
from .extents import TWO_VIEWS, reference_scaled_extents, view_cues, view_means
from .fill import FillFit

#: Each two-photo baseline's fit, as rule two_photo_fit writes it (its ``"method"``).
FITS = {fit.METHOD: fit for fit in (TwoViewFit, FillFit)}

#: A learned two-view model's volume (mL) of the food from its two photos' cues (TWO_VIEW_CUE_NAMES).
LearnedVolume = Callable[[np.ndarray], float]


@dataclass(frozen=True)
class TwoViewAnswer:
    volume_ml: float | None  # None: the two photos do not give one, ``reason`` says why
    reason: str = ""
    method: str = "coin_two_view"
    parts: dict | None = None  # the blend's parts (pairwise_two_view_coin)


def _view_table(top_mask: str, top_reference: Reference, side_mask: str, side_reference: Reference) -> pd.DataFrame:
    """The food's coin-scaled extent from the top and from the side, one row of
    :func:`extents.view_means`, as a training item's: what the ridge and the learned model read."""
    frames = pd.DataFrame([
        {"item_id": "photo", "frame_id": view, "view": view, "ref_object": ref.name, "ref_box": ref.box, "ref_size_m": ref.size_m}
        for view, ref in zip(TWO_VIEWS, (top_reference, side_reference))
    ])
    extents = reference_scaled_extents(frames, {("photo", "top"): top_mask, ("photo", "side"): side_mask})
    return view_means(pd.concat([frames[["item_id", "view"]], extents], axis=1))


def item_cues(top_mask: str, top_reference: Reference, side_mask: str, side_reference: Reference) -> np.ndarray:
    """The food's TWO_VIEW_CUE_NAMES from its two photos, as pairwise_two_view's training items
    have them (``extents.two_view_cues``)."""
    return view_cues(_view_table(top_mask, top_reference, side_mask, side_reference))[0]


def two_view_volume(fit, category: str, top_mask: str, top_reference: Reference | None, side_mask: str,
                    side_reference: Reference | None, learned: LearnedVolume | None = None) -> TwoViewAnswer:
    """A two-photo baseline's volume of a food from its top and side photos' masks and coins
    (``fit``: a :data:`FITS` value), blended with ``learned``'s volume from the same extents
    where given (pairwise_two_view_coin)."""
    missing = [view for view, ref in (("top", top_reference), ("side", side_reference)) if ref is None]
    if missing:
        return TwoViewAnswer(None, f"no coin in the {' and the '.join(missing)} photo: the top photo is estimated alone")
    table = _view_table(top_mask, top_reference, side_mask, side_reference)
    if not np.isfinite(table.to_numpy(dtype=float)).all():
        return TwoViewAnswer(None, "the food's extent could not be measured in both photos: the top photo is estimated alone")
    answer = TwoViewAnswer(float(fit.predict(table, [category])[0]), method=fit.METHOD)
    return answer if learned is None else with_learned(answer, learned(view_cues(table)[0]))


def with_learned(answer: TwoViewAnswer, learned_ml: float) -> TwoViewAnswer:
    """pairwise_two_view_coin: the learned two-view volume and coin_two_view's, blended as in
    the evaluated method (:func:`blend.geometric_blend`)."""
    ml = float(geometric_blend(learned_ml, answer.volume_ml))
    return TwoViewAnswer(ml, method="pairwise_two_view_coin", parts={"pairwise_two_view": learned_ml, answer.method: answer.volume_ml})


def side_photo_volume(
    fit_json: dict, category: str, top_mask: str, top_reference: Reference | None, side_mask: str,
    side_reference: Reference | None, foods_in_photo: int = 1, learned: LearnedVolume | None = None,
) -> tuple[TwoViewAnswer | None, list[str]]:
    """The two-photo answer for a photo with a side photo (None where it is not used), and the
    warnings that say why not: several foods on the top photo, no fit, or a coin missing.
    The fit's baseline (``fit_json["method"]``), or blended with ``learned``'s volume from the
    two photos' cues where given."""
    method = fit_json.get("method", "coin_two_view")
    if foods_in_photo > 1:
        return None, [f"the side photo is not used: the photo shows {foods_in_photo} foods"]
    if fit_json.get("model", "") is None:
        return None, [f"the side photo is not used: {method} is not fitted ({fit_json['reason']})"]
    fit = FITS[method].from_dict(fit_json)
    answer = two_view_volume(fit, category, top_mask, top_reference, side_mask, side_reference, learned)
    return answer, ([] if answer.volume_ml is not None else [f"the side photo is not used: {answer.reason}"])
