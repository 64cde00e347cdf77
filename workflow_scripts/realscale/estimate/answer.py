"""The answer for one food of a user's photo: the model's volume, its blend with the reference
part, the two-photo volume, the plausibility check, the real-scale mesh, mass and kcal."""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from ..blend import WEIGHT, geometric_blend
from ..cues import with_prior_cue
from ..errors import ConfigError
from ..io import load_image, load_npy, read_json, write_json
from ..methods import BLEND_METHODS
from ..plate_share import PART as PLATE_PART, VIEWS as PLATE_VIEWS, share_metric
from ..plausible import plausible_volume
from ..priors import ANY_FOOD, ANY_FOOD_CORRECTION, ReferencePriors, prior_volumes, reference_metric_ml
from ..references import geom_cues
from ..real_scale_mesh import write_real_scale_mesh
from ..scale_model import PairData, load_model, predict_scale, scaled_volumes, uses_prior
from ..two_view import TwoViewAnswer, checked_against_one_photo
from .energy import energy, guessed_food_weights
from .given import Reference

Log = Callable[[str], None]

#: An answer whose size rests on its plate (realscale.plate_share) says what that assumes.
PLATE_WARNING = (
    "no coin or card was found, so half of the size comes from the plate, taken to be as large as the plates of "
    "the model's training photos (synthfood's are 0.18-0.31 m across): a smaller plate makes the food come out "
    "larger; put a coin beside the food, or give <name>.ref.txt, to be sure"
)
#: Settings a model must share with the current run for its features to mean the same.
CARD_KEYS = ("encoder", "feature_version", "recon")
RENDER_KEYS = ("elevations_deg", "views", "resolution", "samples", "background", "colour")
#: What a render key was before it was recorded: a card written before render.colour rendered grey.
RENDER_KEY_DEFAULTS = {"colour": "grey"}


def check_model_card(card_path: str, expected: Mapping, render_config: Mapping, method: str = "pairwise") -> dict:
    """Refuse a model trained with another encoder, reconstructor, render rig or method, naming the setting."""
    card = read_json(card_path)
    for key in CARD_KEYS:
        if card.get(key) != expected[key]:
            raise ConfigError(
                f"model {card_path} was trained with {key} = {card.get(key)!r} but this run uses "
                f"{expected[key]!r}; retrain, or set the matching {key} in config"
            )
    trained_render = card.get("render", {})
    for key in RENDER_KEYS:
        trained, now = (given.get(key, RENDER_KEY_DEFAULTS.get(key)) for given in (trained_render, render_config))
        if trained != now:
            raise ConfigError(
                f"model {card_path} was trained on renders with render.{key} = {trained!r} "
                f"but this run renders with {now!r}"
            )
    if card.get("method") != method:
        raise ConfigError(
            f"model {card_path} is a {card.get('method')!r} model but the estimate needs a {method!r} one (estimate.method); "
            f"point estimate.model_dir at a {method} model"
        )
    return card


@dataclass(frozen=True)
class EstimateInputs:
    """The files one photo's estimate reads: the model and what the chain made of the photo."""

    model: str  # the pairwise model (model.pt)
    photo_feature: str  # the photo's embedding (.npy, (d,))
    render_feature: str  # the embeddings of the views of its reconstruction (.npy, (views, d))
    mesh: str  # the canonical reconstruction
    sidecar: str  # the reconstruction's JSON (V_recon, backend)
    meta: str  # what preparing the photo did (:func:`prepare_photo`'s JSON)
    mask: str = ""  # the food mask (the geometric cues of pairwise_geom)
    plate_mask: str = ""  # the plate found in the photo (all black: none); "" when not searched
    reference_fit: str = ""  # a blend's reference part, fitted on the training photos (coin_prior's JSON)
    plate_fit: str = ""  # its plate part where no reference object is found (realscale.plate_share's JSON); "" off


def estimate_photo(
    name: str, inputs: EstimateInputs, card: Mapping, category: str, foods: Mapping, view_idx: np.ndarray,
    out_json: str, out_glb: str, log: Log = print, reference: Reference | None = None, blend: str | None = None,
    two_view: TwoViewAnswer | None = None, extra: Mapping | None = None, extra_warnings: Sequence[str] = (),
    plausibility: bool = True, mask_problems: Sequence[str] = (), category_guessed: bool = False, view: str = "",
    top_weight: float = 0.0, category_top: Sequence[Mapping] = (),
) -> dict:
    """Predict the volume scale, write the real-scale mesh (metres) and the JSON answer.

    ``card``: the model's ``model.json`` (:func:`check_model_card`). A model with geometric cues
    reads them from the food mask, the plate mask and the ``reference`` object. A ``blend``
    (``methods.BLEND_METHODS``) averages the model's volume in log space with its reference part's
    (``inputs.reference_fit``) where there is a reference object; the reference part takes the
    correction of the photo's ``view`` (:mod:`realscale.find.view`; "" unknown: over all views),
    and that of all foods where the category was ``category_guessed`` by a probe of rendered foods alone. ``two_view``, the volume from a
    side photo too (:mod:`realscale.two_view`), takes the one-photo volume's place (or, with
    ``top_weight``, is blended with it in log space at that weight), unless its
    coins were only cross-checked and it lies far from the one-photo volume
    (:func:`~realscale.two_view.checked_against_one_photo`); ``parts`` keeps them all. ``extra``
    keys are added to the answer, ``extra_warnings`` to its warnings. With ``plausibility``,
    nothing of known size or a failed mask check (``mask_problems``) gives the typical portion,
    and a volume outside the category's plausible range its nearest end (:mod:`realscale.plausible`), unless ``category_guessed`` by a probe of
    rendered foods alone (:func:`photo_warnings`); ``model_volume_ml`` keeps the model's number.
    Such a guess, or no category at all, with the probe's ``category_top`` guesses, gives
    ``food_weights``: the mixture of foods whose masses and kcal its intervals span
    (:mod:`realscale.estimate.energy`)."""
    seen = _model_volume(inputs, reference, view_idx)
    volume = Volume(seen.volume_ml, seen.std_ml, blend or card.get("method"))
    # a category that a probe of rendered foods guessed is no ground for the food's size range,
    # nor for the correction of a blend's reference part
    trusted = not _untrusted_guess(card.get("training_data"), category_guessed)
    if blend:
        volume = _blended(name, blend, volume, seen, inputs, category, reference, log, category_trusted=trusted, view=view)
    two_view, cross_check_warnings = checked_against_one_photo(two_view, volume.ml) if two_view else (None, [])
    two_photos = two_view is not None and two_view.volume_ml is not None
    if two_photos:
        volume = _with_side_photo(name, volume, two_view, log, top_weight)
    # a two-photo volume is scaled by the coins of both photos (perhaps cross-checked ones)
    has_scale_cue = seen.plate_found or reference is not None or two_photos
    warnings = [*extra_warnings, *cross_check_warnings, *photo_warnings(card.get("training_data"), category, seen.plate_found, reference is not None or two_photos, category_guessed)]
    if (volume.parts or {}).get(PLATE_PART) is not None and not two_photos:
        warnings.append(PLATE_WARNING)
    model_ml = volume.ml
    checked = plausible_volume(volume.ml, foods.get(category), has_scale_cue, mask_problems) if plausibility and trusted else None
    if checked is not None and checked.warning:
        volume = replace(volume, ml=checked.volume_ml, std_ml=volume.std_ml * checked.volume_ml / volume.ml)
        warnings.append(checked.warning)
    v_used = volume.ml / seen.v_recon
    answer = {
        "name": name,
        "volume_ml": volume.ml,
        "volume_ml_std_over_views": volume.std_ml,
        "model_volume_ml": model_ml,
        **(checked.to_dict() if checked else {"volume_source": "model", "plausible_range_ml": None}),
        "views": int(len(view_idx)),
        **energy(volume.ml, category, foods),
        # a guess of a probe of rendered foods, or no category: the foods whose mass and kcal its intervals span
        "food_weights": guessed_food_weights(category, category_top, foods) if not trusted or not category else None,
        "category": category,
        "method": volume.method,
        "parts": volume.parts,
        # whose correction the reference part took: "category", "family <shape>" or "overall"
        "reference_correction": volume.correction,
        # the top photo's own volume's weight in a two-photo answer (docs/estimate.md#two-photos-of-one-food)
        "two_photo_top_weight": top_weight if two_photos else None,
        "mesh": str(out_glb),
        "mesh_volume_ml": write_real_scale_mesh(inputs.mesh, v_used, out_glb),
        "v_hat": v_used,
        "V_recon": seen.v_recon,
        **_provenance(inputs, card, seen, reference),
        "confident": not warnings,
        "warnings": warnings,
        **(extra or {}),
    }
    write_json(out_json, answer)
    _log_answer(name, answer, log)
    return answer


def _provenance(inputs: EstimateInputs, card: Mapping, seen: "SeenVolume", reference: Reference | None) -> dict:
    """What the answer rests on: the model, the plate and reference object, the reconstruction, the photo."""
    return {
        "trained_on": trained_on(card.get("training_data")),
        "plate_found": seen.plate_found,
        "reference_object": None if reference is None else {"name": reference.name, "box": reference.box, "size_m": reference.size_m},
        "model": {"path": str(inputs.model), **{k: v for k, v in card.items() if k != "info"}},
        "reconstruction": seen.backend,
        "photo": dict(read_json(inputs.meta)),
    }


@dataclass(frozen=True)
class SeenVolume:
    """What the model makes of the photo: its volume (mL) and spread over views, and the cues."""

    volume_ml: float
    std_ml: float
    v_recon: float
    geom: np.ndarray | None  # the geometric cues the model read, (1, g); None for a model without
    plate_found: bool
    backend: str | None  # the reconstruction's backend


@dataclass(frozen=True)
class Volume:
    """The volume an answer gives, as it passes the blend, the second photo and the plausibility check."""

    ml: float
    std_ml: float
    method: str
    parts: dict | None = None  # each part's volume, where two were combined or one replaced
    correction: str | None = None  # whose correction a blend's reference part took


def _model_volume(inputs: EstimateInputs, reference: Reference | None, view_idx: np.ndarray, category: str = "",
                  item_cues: np.ndarray | None = None) -> SeenVolume:
    """The model's volume of the photo. A two-view model reads ``item_cues`` (the food's
    ``extents.TWO_VIEW_CUE_NAMES`` from its two photos) after the photo's own cues, and a
    prior-relative one the log of its ``category``'s prior last, as at training (``cues``)."""
    model = load_model(inputs.model)
    photo = load_npy(inputs.photo_feature, (model.feat_dim,))
    renders = load_npy(inputs.render_feature, (None, model.feat_dim))
    reconstruction = read_json(inputs.sidecar)
    v_recon = float(reconstruction["V_recon"])
    plate_found = bool(inputs.plate_mask) and bool((load_image(inputs.plate_mask, mode="L") > 127).any())
    geom = None
    if model.geom_dim:
        plate = inputs.plate_mask if plate_found else None
        box, size_m = (reference.box, reference.size_m) if reference else (None, None)
        geom = geom_cues(inputs.mask, plate, box, size_m)[None, :]
        if item_cues is not None:
            geom = np.hstack([geom, np.asarray(item_cues, dtype=np.float32)[None, :]])
    data = PairData(
        photo_feats=photo[None, :],
        render_feats=renders[None, :, :],
        photo_render=np.zeros(1, dtype=np.int64),
        target=np.full(1, np.nan, dtype=np.float32),
        geom=geom,
    )
    prior_ml = None
    if uses_prior(model.method):
        prior_ml = prior_volumes(model.priors, pd.DataFrame({"category": [category]}), geom)
        data = with_prior_cue(data, prior_ml)
    v_hat, v_std = predict_scale(model, data, [0], view_idx)
    base = float(scaled_volumes(model.method, [1.0], [v_recon], prior_ml)[0])  # mL per unit of v_hat
    return SeenVolume(float(v_hat[0] * base), float(v_std[0] * base), v_recon, geom, plate_found,
                      reconstruction.get("backend"))


def _blended(name: str, blend: str, volume: Volume, seen: SeenVolume, inputs: EstimateInputs, category: str,
             reference: Reference | None, log: Log, category_trusted: bool = True, view: str = "") -> Volume:
    """The blend of the model's volume with its reference part's, where the photo shows a reference
    object. The reference part scales the food's area by its category's correction at the photo's
    ``view`` (over all its views where the training photos show none so, or the view is unknown).
    A category that is an untrusted guess (not ``category_trusted``) would set it off by the ratio
    of two foods' corrections, so it takes the correction of all foods at that view instead
    (docs/experiments.md#a-photos-view-from-its-plate)."""
    learned_name, reference_name = BLEND_METHODS[blend]
    v_reference, correction = None, None
    if reference is not None:
        geom = seen.geom if seen.geom is not None else geom_cues(inputs.mask, None, reference.box, reference.size_m)[None, :]
        fit = ReferencePriors.from_dict(read_json(inputs.reference_fit)["priors"])
        food = category if category_trusted else ANY_FOOD
        v_reference = float(fit.lookup([food], [view], reference_metric_ml(geom))[0])
        correction = fit.correction_source(category) if category_trusted else ANY_FOOD_CORRECTION
        if not category_trusted:
            log(f"{name}: {category!r} is a guess; {reference_name} takes the correction of all foods")
        elif correction != "category":
            whose = "all training photos" if correction == "overall" else f"its {correction}"
            log(f"{name}: no training photo shows a {category!r}; {reference_name} takes the correction of {whose}")
    parts = {learned_name: volume.ml, reference_name: v_reference}
    log(f"{name}: {blend} = {learned_name} {parts[learned_name]:.1f} mL with {reference_name} "
        + ("(no reference object in the photo: not blended)" if v_reference is None else f"{v_reference:.1f} mL (the correction of {view or 'all'} views)"))
    if inputs.plate_fit:  # used only where there is no reference object
        parts[PLATE_PART] = _plate_part(inputs, reference, seen, category if category_trusted else ANY_FOOD, view)
    ml, std_ml = volume.ml, volume.std_ml
    v_part = v_reference if v_reference is not None else parts.get(PLATE_PART)
    if v_part is not None and math.isfinite(v_part) and v_part > 0:
        ml = float(geometric_blend(volume.ml, v_part))
        std_ml *= WEIGHT * ml / volume.ml  # first order: dV/dV_learned of the blend
    if parts.get(PLATE_PART) is not None:
        log(f"{name}: no reference object, so {learned_name} is blended with {PLATE_PART} {parts[PLATE_PART]:.1f} mL "
            f"(the food's share of the plate seen from above): {ml:.1f} mL")
    return Volume(ml, std_ml, volume.method, parts, correction)


def _plate_part(inputs: EstimateInputs, reference: Reference | None, seen: "SeenVolume", food: str, view: str) -> float | None:
    """:mod:`realscale.plate_share`'s volume of the food where the photo has no reference object
    and its plate is seen from above (``view``); else None."""
    if reference is not None or not seen.plate_found or view not in PLATE_VIEWS:
        return None
    fitted = read_json(inputs.plate_fit, "plate part fit")
    if not fitted.get("training_photos"):  # no training photo had a plate seen from above
        return None
    metric = share_metric(load_image(inputs.mask, mode="L") > 127, load_image(inputs.plate_mask, mode="L") > 127)
    if not math.isfinite(metric):
        return None
    v_plate = float(ReferencePriors.from_dict(fitted["priors"]).lookup([food], [view], [metric])[0])
    return v_plate if math.isfinite(v_plate) and v_plate > 0 else None


def _with_side_photo(name: str, volume: Volume, two_view: TwoViewAnswer, log: Log, top_weight: float = 0.0) -> Volume:
    """The two-photo volume (coin_fill's, coin_two_view's, or the latter's blend with the learned
    two-view model's) blended in log space with the top photo's own volume at ``top_weight`` (0:
    the two-photo volume alone). ``parts`` keeps each, the top photo's under its method's name."""
    ml = float(geometric_blend(volume.ml, two_view.volume_ml, top_weight))
    log(f"{name}: {two_view.method} {two_view.volume_ml:.1f} mL from the top and the side photo"
        + (f", blended at weight {top_weight:g} with the top photo's {volume.method} {volume.ml:.1f} mL: {ml:.1f} mL"
           if top_weight else f", in place of {volume.method} {volume.ml:.1f} mL"))
    parts = {**(volume.parts or {}), volume.method: volume.ml, **(two_view.parts or {two_view.method: two_view.volume_ml})}
    return Volume(ml, volume.std_ml * ml / volume.ml, two_view.method, parts, volume.correction)


def learned_volume(inputs: EstimateInputs, reference: Reference | None, view_idx: np.ndarray, category: str,
                   item_cues: np.ndarray) -> float:
    """A two-view model's volume (mL) of the photo of ``inputs`` (whose ``model`` it is), with
    its food's ``item_cues`` from both photos."""
    return _model_volume(inputs, reference, view_idx, category, item_cues).volume_ml


def _log_answer(name: str, answer: Mapping, log: Log) -> None:
    kcal = "n/a" if answer["kcal"] is None else f"{answer['kcal']:.0f} kcal"
    log(f"{name}: {answer['volume_ml']:.1f} mL (± {answer['volume_ml_std_over_views']:.1f} over views), {kcal}")
    for warning in answer["warnings"]:
        log(f"{name}: warning: {warning}")


def trained_on(summary: Mapping | None) -> str:
    """One line on the model's training data, from its card's ``training_data``."""
    if not summary:
        return "unknown (the model card predates training_data)"
    datasets = ", ".join(summary["datasets"]) or "unknown"
    synthetic = " (procedural foods photographed by Blender)" if summary["datasets"] == ["synthfood"] else ""
    return f"{datasets}{synthetic}: {summary['items']} items, {summary['photos']} photos, {len(summary['categories'])} categories"


def _untrusted_guess(summary: Mapping | None, category_guessed: bool) -> bool:
    """Whether the category is a probe's guess and the model's training data (its card's
    ``training_data``) was synthfood alone: a guess that is more often wrong than right."""
    return category_guessed and list((summary or {}).get("datasets", [])) == ["synthfood"]


def photo_warnings(
    summary: Mapping | None, category: str, plate_found: bool, has_reference: bool, category_guessed: bool = False
) -> list[str]:
    """Why an estimate of this photo should not be trusted as a confident number, if it should not.

    A photo outside what the model saw in training gets no less of a number, but the answer
    says so: a food category it never saw, a photo with nothing of known size in it, or a
    category guessed (``category_guessed``) by a probe that saw only rendered foods, which is
    more often wrong than right on real photos (docs/experiments.md#a-foods-category-by-its-look).
    """
    warnings = []
    if category and _untrusted_guess(summary, category_guessed):
        warnings.append(
            f"the food's category, {category!r}, is a guess of a probe that saw only rendered foods and is "
            "often wrong on real photos, so its size range is not checked: name the food in <name>.txt "
            "for its own size range, density and kcal"
        )
    categories = list((summary or {}).get("categories", []))
    if categories and category and category not in categories:
        warnings.append(
            f"the model never saw a {category!r} in training (it saw {', '.join(categories)}); its size "
            "is guessed from other foods"
        )
    if not category:
        warnings.append(
            "the food's category is unknown (no <name>.txt, and the category probe was unsure): the "
            "size takes no category's correction, and mass and kcal have no single number, only the interval of the foods it may be"
        )
    if not plate_found and not has_reference:
        warnings.append(
            "no plate or reference object was found in the photo: nothing in it has a known size, so "
            "the volume rests on how far away the training photos' cameras were"
        )
    return warnings
