"""One food from two photos: the top photo and a side photo (``<name>.side.<ext>``), each scaled
by the coin in it, give a two-photo baseline's volume: coin_fill's (:class:`fill.FillFit`, the
default) or coin_two_view's (:class:`baselines.TwoViewFit`), fitted on the training items that
have both views. With ``estimate.two_photo.method: pairwise_two_view_coin`` coin_two_view's
volume is blended with pairwise_two_view's, the learned model that reads the two photos'
coin-scaled extents beside the top photo's features. Their figures on ECUSTFD, whose every food
is shot from the top and from the side, are in docs/datasets.md.
"""

from __future__ import annotations

import itertools
from dataclasses import dataclass, replace
from typing import Callable, NamedTuple

import cv2
import numpy as np
import pandas as pd

from .baselines import TwoViewFit
from .blend import geometric_blend
from .estimate.given import Reference
from .extents import TWO_VIEWS, reference_scaled_extents, view_cues, view_means
from .fill import FillFit
from .find.given_or_found import ScaleObject, discs
from .io import load_image
from .references import binary_mask, box_measure_px
from .segment.boxes import parse_box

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
    cross_checked: tuple[str, ...] = ()  # the views whose coin is only a best disc, cross-checked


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


def cross_checked_warning(views: tuple[str, ...]) -> str:
    """What an answer says whose coin in ``views`` is only a cross-checked best disc (the answer
    is then not confident)."""
    photos = " and the ".join(views)
    return (
        f"the coin of the {photos} photo is the coin finder's best disc, which agrees on the food's width "
        "with the other photo's coin but is not one the finder trusts alone: put a <name>.ref.txt beside each photo to be sure"
    )


#: How far (a factor) the food's width seen from the side may lie below its footprint's narrowest
#: and above its widest extent seen from the top for the two photos' coins to agree. Below is
#: wider: seen from above, the food's widest section is nearer the camera than the coin on the
#: table, so it reads wider than from the side (docs/experiments.md#coins-cross-checked-between-two-photos).
WIDTH_TOLERANCE_BELOW, WIDTH_TOLERANCE_ABOVE = 1.4, 1.15

#: A two-photo volume from cross-checked discs is refused where it lies further than this factor
#: from the top photo's own estimate: two false discs of one size pass the width check, and a
#: disc 1.44 times the coin's size puts the volume off by 3
#: (docs/experiments.md#coins-cross-checked-between-two-photos).
CROSS_CHECK_MAX_RATIO = 3.0


#: Beside the other photo's own coin, a photo's best discs tried in turn against it: as many as the
#: coin finder's file lists (rule find, ``coin_candidates``'s ``keep``).
MAX_DISCS_TRIED = 3


def _footprint_px(mask: np.ndarray) -> tuple[float, float]:
    """The food's narrowest and widest extent (pixels) seen from the top: its mask's smallest
    enclosing rotated rectangle."""
    points = np.column_stack(np.nonzero(mask)[::-1]).astype(np.float32)
    (_, _), (a, b), _ = cv2.minAreaRect(points)
    return float(min(a, b)) + 1.0, float(max(a, b)) + 1.0


def _metres_per_px(reference: Reference) -> float:
    return reference.size_m / box_measure_px(parse_box(reference.box), "disc")


def widths_agree(top_mask: str, top_reference: Reference, side_mask: str, side_reference: Reference) -> bool:
    """Whether, under the two photos' scales, the food's width seen from the side lies between
    its narrowest and widest extent seen from the top (its mask's smallest rotated rectangle),
    within WIDTH_TOLERANCE_BELOW and WIDTH_TOLERANCE_ABOVE. A wrong disc sets its photo's scale
    off by its size against the coin's, which the other photo's coin does not share."""
    return _widths_agree(_load_mask(top_mask), top_reference, _load_mask(side_mask), side_reference)


def _load_mask(path: str) -> np.ndarray:
    return binary_mask(load_image(path, mode="L"))


def _widths_agree(top: np.ndarray, top_reference: Reference, side: np.ndarray, side_reference: Reference) -> bool:
    if not top.any() or not side.any():
        return False
    narrow_px, wide_px = _footprint_px(top)
    columns = np.nonzero(side.any(axis=0))[0]
    width = float(columns[-1] - columns[0] + 1) * _metres_per_px(side_reference)
    top_m = _metres_per_px(top_reference)
    return narrow_px * top_m / WIDTH_TOLERANCE_BELOW <= width <= wide_px * top_m * WIDTH_TOLERANCE_ABOVE


class Pairing(NamedTuple):
    """The two photos' references as the two-photo estimate reads them (:func:`paired_references`)."""

    top: Reference | None
    side: Reference | None
    cross_checked: tuple[str, ...] = ()  # the views whose coin is only a cross-checked disc
    disagreed: tuple[str, ...] = ()  # the views without a coin of their own whose discs were tried in vain


def paired_references(top: ScaleObject, side: ScaleObject, top_coins_json: str | None, side_coins_json: str | None,
                      top_mask: str, side_mask: str, coin) -> Pairing:
    """The references that the two-photo estimate reads, the views whose coin is only
    cross-checked, and those whose discs were tried but did not agree. Each photo keeps its own
    (given or found); a photo without one takes a disc of the coin finder's file (its
    ``candidates``) as ``coin`` (find.coin_object's row of the reference objects, or None),
    where the two photos then agree (:func:`widths_agree`). Beside
    the other photo's own coin that is the first of its best discs that agrees (the best is
    often a bolt or a cable's bend where the coin is the second or third); where neither photo
    has its own, only both best discs, since pairs of false discs of one size agree as well
    (docs/experiments.md#coins-cross-checked-between-two-photos)."""
    own = {"top": top.reference, "side": side.reference}
    if all(own.values()) or coin is None:
        return Pairing(own["top"], own["side"])
    tried = MAX_DISCS_TRIED if any(own.values()) else 1
    choices = {}
    for view, path in (("top", top_coins_json), ("side", side_coins_json)):
        choices[view] = [own[view]] if own[view] is not None else [ref for ref, _ in discs(path, coin)[:tried]] if path else []
    if not (choices["top"] and choices["side"]):
        return Pairing(own["top"], own["side"])
    top_array, side_array = _load_mask(top_mask), _load_mask(side_mask)
    lacking = tuple(view for view in own if own[view] is None)
    for top_ref, side_ref in itertools.product(choices["top"], choices["side"]):
        if _widths_agree(top_array, top_ref, side_array, side_ref):
            return Pairing(top_ref, side_ref, lacking)
    return Pairing(own["top"], own["side"], disagreed=lacking)


def disagreed_reason(disagreed: tuple[str, ...]) -> str:
    """Why a pair whose discs were tried in vain (``disagreed``: the views without a coin of their
    own) is not used: most often a mask that holds more than the food (a plate seen from the side)."""
    if len(disagreed) == 2:
        found = "the best discs of the top and the side photo do not agree on the food's width"
    else:
        other = "top" if disagreed == ("side",) else "side"
        found = f"no disc of the {disagreed[0]} photo agrees with the {other} photo's coin on the food's width"
    return (
        f"{found}: a mask may hold more than the food (the side photo's often takes its plate; the answer's "
        "picture shows both masks), or the coin is not among the finder's best discs; a food box or the coin's "
        "box beside each photo (<name>.box.txt, <name>.side.box.txt, <name>.ref.txt, <name>.side.ref.txt) "
        "settles it. The top photo is estimated alone"
    )


def side_photo_record(side: ScaleObject, used: bool, top_ref: Reference | None,
                      side_ref: Reference | None, cross_checked: tuple[str, ...]) -> dict:
    """The answer's ``side_photo``: the side photo's own coin, whether it was used, and the
    coins of both photos where one of them was cross-checked (``views``: whose)."""
    record = {"reference_object": side.to_dict(), "used": bool(used)}
    if cross_checked:
        record["cross_checked_coins"] = {"name": side_ref.name, "top": top_ref.box, "side": side_ref.box, "views": list(cross_checked)}
    return record


def side_photo_volume(
    fit_json: dict, category: str, top_mask: str, top_reference: Reference | None, side_mask: str,
    side_reference: Reference | None, foods_in_photo: int = 1, learned: LearnedVolume | None = None,
    cross_checked: tuple[str, ...] = (), disagreed: tuple[str, ...] = (),
) -> tuple[TwoViewAnswer | None, list[str]]:
    """The two-photo answer for a photo with a side photo (None where it is not used), and the
    warnings that say why not: several foods on the top photo, no fit, a coin missing, or discs
    that did not agree with the other photo (the views ``disagreed``, :class:`Pairing`); and
    whose coin was only cross-checked (the views ``cross_checked``). The volume is the fit's
    baseline's (``fit_json["method"]``), blended with ``learned``'s from the two photos' cues
    where given."""
    method = fit_json.get("method", "coin_two_view")
    if foods_in_photo > 1:
        return None, [f"the side photo is not used: the photo shows {foods_in_photo} foods"]
    if fit_json.get("model", "") is None:
        return None, [f"the side photo is not used: {method} is not fitted ({fit_json['reason']})"]
    if disagreed:
        reason = disagreed_reason(disagreed)
        return TwoViewAnswer(None, reason), [f"the side photo is not used: {reason}"]
    fit = FITS[method].from_dict(fit_json)
    answer = two_view_volume(fit, category, top_mask, top_reference, side_mask, side_reference, learned)
    if answer.volume_ml is None:
        return answer, [f"the side photo is not used: {answer.reason}"]
    return replace(answer, cross_checked=tuple(cross_checked)), []


def checked_against_one_photo(answer: TwoViewAnswer, one_photo_ml: float) -> tuple[TwoViewAnswer, list[str]]:
    """The two-photo answer, checked against the top photo's own volume where its coins were only
    cross-checked, and the warnings: whose coin was cross-checked, or, beyond
    CROSS_CHECK_MAX_RATIO, that the side photo is not used (the answer's ``volume_ml`` None)."""
    if answer.volume_ml is None or not answer.cross_checked:
        return answer, []
    ratio = max(answer.volume_ml / one_photo_ml, one_photo_ml / answer.volume_ml)
    if ratio <= CROSS_CHECK_MAX_RATIO:
        return answer, [cross_checked_warning(answer.cross_checked)]
    reason = (
        f"the best discs of both photos agree on the food's width but give {answer.volume_ml:.0f} mL, "
        f"{ratio:.1f} times the top photo's own {one_photo_ml:.0f} mL (more than {CROSS_CHECK_MAX_RATIO:g}): "
        "they are likely not coins; put a <name>.ref.txt beside each photo"
    )
    return replace(answer, volume_ml=None, reason=reason), [f"the side photo is not used: {reason}"]
