"""Estimating a user's own photo: volume (mL), energy (kcal) and a real-scale mesh.

The chain is the same as for test items (segment, reconstruct, render, embed,
predict, scale); this module holds the parts that only a single photo needs:
preparing the photo, checking that a (possibly copied) model fits the current
settings, writing the answer, and the one-page picture.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from .errors import ConfigError, InputError
from .io import atomic_path, image_size, load_image, load_npy, read_json, save_image, write_csv, write_json
from .layout import ID_REGEX, check_item_id
from .methods import BLEND_METHODS
from .plausible import plausible_volume
from .render import read_views
from .segment import box_text, checked_box, parse_box, plate_in_photo, scaled_box

# The workflow's parse imports this module (to find the photos in inputs/), so references (cv2),
# priors and blend (pandas) and scale_model (torch) are imported inside the functions that need them.

Log = Callable[[str], None]

#: A photo's k-th food (k >= 2, largest first) is estimated as the unit ``<photo>~<k>``; its
#: first is the unit ``<photo>``. Photo names never hold the mark (:func:`check_item_id`).
UNIT_MARK = "~"
UNIT_REGEX = rf"{ID_REGEX}(?:{UNIT_MARK}[0-9]+)?"


def food_unit(photo: str, index: int) -> str:
    """The estimate unit of ``photo``'s ``index``-th food (1-based)."""
    return photo if index == 1 else f"{photo}{UNIT_MARK}{index}"


def unit_parts(unit: str) -> tuple[str, int]:
    """``(photo, index)`` of an estimate unit: ``"lunch~2"`` -> ``("lunch", 2)``, ``"lunch"`` -> ``("lunch", 1)``."""
    photo, mark, index = unit.partition(UNIT_MARK)
    if not mark:
        return unit, 1
    if not index.isdigit() or int(index) < 2:
        raise ValueError(f"estimate {unit!r}: after {UNIT_MARK!r} comes the food's number, 2 or more")
    return photo, int(index)


#: Photos are worked on at most this large (pixels, longest side); larger ones are downscaled with a note.
MAX_PHOTO_SIDE = 1024
#: Settings a model must share with the current run for its features to mean the same.
CARD_KEYS = ("encoder", "feature_version", "recon")
RENDER_KEYS = ("elevations_deg", "views", "resolution", "samples", "background")


def prepare_photo(source: str, out_png: str, max_side: int = MAX_PHOTO_SIDE, log: Log = print) -> dict:
    """Decode any image, downscale huge ones, and save an RGB PNG; returns what was done."""
    pixels = load_image(source, mode="RGB", max_side=max_side)  # names the file if it is not an image
    original = image_size(source)  # as displayed: boxes beside the photo are drawn in this frame
    note = ""
    if max(original) > max_side:
        note = f"downscaled from {original[0]}x{original[1]} to {pixels.shape[1]}x{pixels.shape[0]} px"
        log(f"{source}: {note}")
    save_image(out_png, pixels)
    return {"source": str(source), "original_size": list(original), "note": note}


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
        if trained_render.get(key) != render_config.get(key):
            raise ConfigError(
                f"model {card_path} was trained on renders with render.{key} = {trained_render.get(key)!r} "
                f"but this run renders with {render_config.get(key)!r}"
            )
    if card.get("method") != method:
        raise ConfigError(
            f"model {card_path} is a {card.get('method')!r} model but the estimate needs a {method!r} one (estimate.method); "
            f"point estimate.model_dir at a {method} model"
        )
    return card


@dataclass(frozen=True)
class Reference:
    """An object of known size in a user's photo: its name, box (prepared-photo pixels) and size."""

    name: str
    box: str  # "x0,y0,x1,y1"
    size_m: float


def read_reference(
    ref_file: str | None, references: Mapping, original_size: Sequence[int], photo_size: Sequence[int]
) -> Reference | None:
    """``<name>.ref.txt``: an object of ``config/reference_objects.csv`` and its box in the original
    photo's pixels, e.g. ``coin_cny_1yuan 82,334,144,392``; None without the file."""
    if not ref_file:
        return None
    words = Path(ref_file).read_text().split()
    if len(words) != 2:
        raise InputError(
            f"reference file {ref_file}: write '<object> x0,y0,x1,y1' (an object of the reference-object "
            f"table, e.g. coin_cny_1yuan), got {' '.join(words)!r}",
            path=ref_file,
        )
    name, given = words
    if name not in references:
        raise InputError(f"reference file {ref_file}: {name!r} is not a known object ({', '.join(sorted(references))})", path=ref_file)
    box = scaled_box(parse_box(checked_box(given, ref_file, None, f"the {name} box")), original_size, photo_size)
    return Reference(name=name, box=box_text(box), size_m=float(references[name].size_m))


def find_plate_mask(photo_png: str, out_png: str) -> bool:
    """Write the plate of a user's photo as a mask of its fitted ellipse (all black when none is
    found); return whether one was found."""
    plate = plate_in_photo(photo_png)
    if plate is None:
        height, width = load_image(photo_png, mode="L").shape
        save_image(out_png, np.zeros((height, width), dtype=np.uint8))
        return False
    save_image(out_png, plate[0].astype(np.uint8) * 255)
    return True


def read_category(category_file: str | None, default: str, food: int = 1) -> str:
    """The category of the photo's ``food``-th food from ``<name>.txt`` (the first word of its
    ``food``-th non-empty line: one line per food, in the order of the boxes), else ``default``."""
    if category_file and Path(category_file).is_file():
        lines = [line.split() for line in Path(category_file).read_text().splitlines() if line.strip()]
        if len(lines) >= food:
            return lines[food - 1][0].strip().lower()
    return default


def energy(volume_ml: float, category: str, foods: Mapping) -> dict:
    """kcal from volume via the category's density and energy density; empty with a reason if unknown."""
    spec = foods.get(category)
    if spec is None:
        reason = f"category {category!r} is not in the foods table" if category else "no category given"
        return {"kcal": None, "mass_g": None, "food": None, "kcal_reason": reason}
    mass_g = volume_ml * spec.density_g_per_ml
    return {
        "kcal": mass_g * spec.kcal_per_g,
        "mass_g": mass_g,
        "food": {
            "category": category,
            "fndds_code": spec.fndds_code,
            "description": spec.fndds_description,
            "density_g_per_ml": spec.density_g_per_ml,
            "kcal_per_g": spec.kcal_per_g,
        },
        "kcal_reason": "",
    }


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


def estimate_photo(
    name: str,
    inputs: EstimateInputs,
    card: Mapping,
    category: str,
    foods: Mapping,
    view_idx: np.ndarray,
    out_json: str,
    out_glb: str,
    log: Log = print,
    reference: Reference | None = None,
    blend: str | None = None,
    two_view_ml: float | None = None,
    extra: Mapping | None = None,
    extra_warnings: Sequence[str] = (),
    plausibility: bool = True,
) -> dict:
    """Predict the volume scale, write the real-scale mesh (metres) and the JSON answer.

    ``card`` is the model's ``model.json``, as returned by :func:`check_model_card`. A model
    with geometric cues (pairwise_geom) reads them from the food mask, the plate mask and the
    ``reference`` object, as its training photos' cues were read. A ``blend``
    (``methods.BLEND_METHODS``) then averages the model's volume in log space with its reference
    part's (``inputs.reference_fit``) where the photo shows a reference object; the answer's
    ``parts`` holds both. ``two_view_ml``, coin_two_view's volume from this photo and a side
    photo of the food (:mod:`.two_view`), takes the place of the one-photo volume, which
    ``parts`` keeps. ``extra`` keys (what was given or found) are added to the answer, and
    ``extra_warnings`` (a failed mask check) to its warnings. With ``plausibility``, a photo with
    nothing of known size gets its category's typical portion, and a volume outside the
    category's plausible range its nearest end (:mod:`.plausible`); ``model_volume_ml`` keeps
    the model's own number.
    """
    # Deferred (the note at the top): the parse and the other estimate jobs need none of these.
    from .blend import WEIGHT, geometric_blend  # pandas
    from .priors import ReferencePriors, reference_metric_ml  # pandas, cv2
    from .references import geom_cues  # cv2
    from .scale_model import PairData, load_model, predict_scale, write_real_scale_mesh  # torch (~3.5 s)

    photo_meta = read_json(inputs.meta)
    model = load_model(inputs.model)
    photo = load_npy(inputs.photo_feature, (model.feat_dim,))
    renders = load_npy(inputs.render_feature, (None, model.feat_dim))
    reconstruction = read_json(inputs.sidecar)
    v_recon = float(reconstruction["V_recon"])
    plate_found = bool(inputs.plate_mask) and bool((load_image(inputs.plate_mask, mode="L") > 127).any())
    geom = None
    if model.geom_dim:
        cues = geom_cues(
            inputs.mask,
            inputs.plate_mask if plate_found else None,
            reference.box if reference else None,
            reference.size_m if reference else None,
        )
        geom = cues[None, :]
    data = PairData(
        photo_feats=photo[None, :],
        render_feats=renders[None, :, :],
        photo_render=np.zeros(1, dtype=np.int64),
        target=np.full(1, np.nan, dtype=np.float32),
        geom=geom,
    )
    v_hat, v_std = predict_scale(model, data, [0], view_idx)
    volume_ml = float(v_hat[0] * v_recon)
    std_ml = float(v_std[0] * v_recon)
    parts, reference_correction = None, None
    if blend:
        learned_name, reference_name = BLEND_METHODS[blend]
        v_reference = None
        if reference is not None:
            if geom is None:
                geom = geom_cues(inputs.mask, None, reference.box, reference.size_m)[None, :]
            fit = ReferencePriors.from_dict(read_json(inputs.reference_fit)["priors"])
            # the view of a user's photo is unknown: the category's correction over all views
            v_reference = float(fit.lookup([category], [""], reference_metric_ml(geom))[0])
            reference_correction = fit.correction_source(category)
            if reference_correction != "category":
                whose = "all training photos" if reference_correction == "overall" else f"its {reference_correction}"
                log(f"{name}: no training photo shows a {category!r}; {reference_name} takes the correction of {whose}")
        parts = {learned_name: volume_ml, reference_name: v_reference}
        if v_reference is not None and math.isfinite(v_reference) and v_reference > 0:
            blended = float(geometric_blend(volume_ml, v_reference))
            std_ml *= WEIGHT * blended / volume_ml  # first order: dV/dV_learned of the blend
            volume_ml = blended
        log(f"{name}: {blend} = {learned_name} {parts[learned_name]:.1f} mL with {reference_name} "
            + ("(no reference object in the photo: not blended)" if v_reference is None else f"{v_reference:.1f} mL"))
    method = blend or card.get("method")
    if two_view_ml is not None:  # the top and the side photo, each scaled by its coin
        log(f"{name}: coin_two_view {two_view_ml:.1f} mL from the top and the side photo, in place of {method} {volume_ml:.1f} mL")
        parts = {**(parts or {method: volume_ml}), "coin_two_view": two_view_ml}
        std_ml *= two_view_ml / volume_ml
        volume_ml, method = two_view_ml, "coin_two_view"
    warnings = [*extra_warnings, *photo_warnings(card.get("training_data"), category, plate_found, has_reference=reference is not None)]
    model_ml = volume_ml
    checked = plausible_volume(volume_ml, foods.get(category), plate_found or reference is not None) if plausibility else None
    if checked is not None and checked.warning:
        std_ml *= checked.volume_ml / volume_ml
        volume_ml = checked.volume_ml
        warnings.append(checked.warning)
    v_used = volume_ml / v_recon
    mesh_ml = write_real_scale_mesh(inputs.mesh, v_used, out_glb)
    answer = {
        "name": name,
        "volume_ml": volume_ml,
        "volume_ml_std_over_views": std_ml,
        "model_volume_ml": model_ml,
        **(checked.to_dict() if checked else {"volume_source": "model", "plausible_range_ml": None}),
        "views": int(len(view_idx)),
        **energy(volume_ml, category, foods),
        "category": category,
        "method": method,
        "parts": parts,
        # whose correction the reference part took: "category", "family <shape>" or "overall"
        "reference_correction": reference_correction,
        "mesh": str(out_glb),
        "mesh_volume_ml": mesh_ml,
        "v_hat": v_used,
        "V_recon": v_recon,
        "trained_on": trained_on(card.get("training_data")),
        "plate_found": plate_found,
        "reference_object": None if reference is None else {"name": reference.name, "box": reference.box, "size_m": reference.size_m},
        "confident": not warnings,
        "warnings": warnings,
        "model": {"path": str(inputs.model), **{k: v for k, v in card.items() if k != "info"}},
        "reconstruction": reconstruction.get("backend"),
        "photo": dict(photo_meta),
        **(extra or {}),
    }
    write_json(out_json, answer)
    kcal = "n/a" if answer["kcal"] is None else f"{answer['kcal']:.0f} kcal"
    log(f"{name}: {volume_ml:.1f} mL (± {answer['volume_ml_std_over_views']:.1f} over views), {kcal}")
    for warning in warnings:
        log(f"{name}: warning: {warning}")
    return answer


def trained_on(summary: Mapping | None) -> str:
    """One line on the model's training data, from its card's ``training_data``."""
    if not summary:
        return "unknown (the model card predates training_data)"
    datasets = ", ".join(summary["datasets"]) or "unknown"
    synthetic = " (procedural foods photographed by Blender)" if summary["datasets"] == ["synthfood"] else ""
    return f"{datasets}{synthetic}: {summary['items']} items, {summary['photos']} photos, {len(summary['categories'])} categories"


def photo_warnings(summary: Mapping | None, category: str, plate_found: bool, has_reference: bool) -> list[str]:
    """Why an estimate of this photo should not be trusted as a confident number, if it should not.

    A photo outside what the model saw in training gets no less of a number, but the answer
    says so: a food category it never saw, or a photo with nothing of known size in it.
    """
    warnings = []
    categories = list((summary or {}).get("categories", []))
    if categories and category and category not in categories:
        warnings.append(
            f"the model never saw a {category!r} in training (it saw {', '.join(categories)}); its size "
            "is guessed from other foods"
        )
    if not category:
        warnings.append(
            "the food's category is unknown (no <name>.txt, and the category probe was unsure): the "
            "size takes no category's correction, and kcal cannot be computed"
        )
    if not plate_found and not has_reference:
        warnings.append(
            "no plate or reference object was found in the photo: nothing in it has a known size, so "
            "the volume rests on how far away the training photos' cameras were"
        )
    return warnings


def _photo_answers(first_json: str) -> list[tuple[str, dict]]:
    """The answers of a photo's foods, from its first food's: ``[(unit, answer), ...]``."""
    first = read_json(first_json)
    units = [food["name"] for food in first.get("foods", [])[1:]]
    return [(first["name"], first)] + [(unit, read_json(Path(first_json).with_name(f"{unit}.json"))) for unit in units]


def collect_estimates(json_paths: Sequence[str], out_csv: str) -> None:
    """One row per food of each photo, from the photos' (first foods') answers."""
    import pandas as pd  # deferred (~1.2 s): the other estimate jobs write no table

    rows = []
    for unit, answer in (pair for path in json_paths for pair in _photo_answers(path)):
        photo, index = unit_parts(unit)
        rows.append(
            {
                "name": answer["name"],
                "photo": photo,
                "food": index,
                "category": answer["category"],
                "method": answer.get("method", ""),
                "volume_ml": answer["volume_ml"],
                "volume_ml_std": answer["volume_ml_std_over_views"],
                "interval_lo_ml": (answer.get("interval_ml") or [None, None])[0],
                "interval_hi_ml": (answer.get("interval_ml") or [None, None])[1],
                "volume_source": answer.get("volume_source", "model"),
                "model_volume_ml": answer.get("model_volume_ml", answer["volume_ml"]),
                "kcal": answer["kcal"],
                "kcal_reason": answer["kcal_reason"],
                "mesh": answer["mesh"],
                "confident": answer["confident"],
                "food_source": (answer.get("food_found") or {}).get("source", ""),
                "category_source": (answer.get("category_found") or {}).get("source", ""),
                "scale_object": (answer.get("reference_object") or {}).get("name", ""),
                "scale_source": (answer.get("reference_object") or {}).get("source", ""),
                "note": answer["photo"].get("note", ""),
            }
        )
    write_csv(out_csv, pd.DataFrame(rows))


def estimate_figure(
    answer_json: str, photo_png: str, mask_png: str, render_dir: str, render_settings, out_png: str, n_views: int = 3
) -> None:
    """One page: the photo with the mask outline, renders of the scaled mesh with a cm ruler, and the numbers."""
    import matplotlib  # deferred (~1.5 s): only the figure draws

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt  # after use(): pyplot takes the backend at import

    answer = read_json(answer_json)
    photo = load_image(photo_png)
    mask = load_image(mask_png, mode="L") > 127
    views = read_views(render_dir)
    picks = [views[int(i)] for i in np.linspace(0, len(views) - 1, n_views).round()]
    # Canonical unit -> metres: the mesh was scaled by cbrt(v_hat * 1e-6).
    metres_per_unit = float(np.cbrt(answer["v_hat"] * 1e-6))
    frame_width_units = render_settings.camera_distance * render_settings.sensor_mm / render_settings.focal_mm
    frame_width_cm = 100 * frame_width_units * metres_per_unit

    fig, axes = plt.subplots(1, n_views + 1, figsize=(3.2 * (n_views + 1), 4.2))
    axes[0].imshow(photo)
    axes[0].contour(mask, levels=[0.5], colors="lime", linewidths=1.5)
    scale_object = answer.get("reference_object")
    if scale_object:  # what set the scale, and whether it was given or found
        x0, y0, x1, y1 = parse_box(scale_object["box"])
        axes[0].add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor="yellow", linewidth=1.5))
        score = f" {scale_object['score']:.2f}" if scale_object.get("score") is not None else ""
        axes[0].text(x0, y0 - 4, f"{scale_object['name']} ({scale_object.get('source', 'given')}{score})", color="yellow", fontsize=7)
    food = answer.get("food_found") or {}
    if food.get("box"):  # the food's box: found (with its score) or given
        x0, y0, x1, y1 = food["box"]
        axes[0].add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor="lime", linewidth=1, linestyle="--"))
        score = f" {food['score']:.2f}" if food.get("score") is not None else ""
        axes[0].text(x0, y1 + 12, f"{answer['category'] or 'food'} ({food['source']}{score})", color="lime", fontsize=7)
    for other in answer.get("foods", [])[1:]:  # the photo's other foods, each estimated on its own
        if not other.get("box"):
            continue
        x0, y0, x1, y1 = other["box"]
        axes[0].add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor="orange", linewidth=1, linestyle="--"))
        label = f"{other['category'] or 'food'} {other['volume_ml']:.0f} mL ({other['name']})"
        axes[0].text(x0, y1 + 12, label, color="orange", fontsize=7)
    axes[0].set_title("photo and mask")
    for axis, view in zip(axes[1:], picks):
        image = load_image(Path(render_dir) / view["file"])
        axis.imshow(image)
        width_px = image.shape[1]
        ruler_cm = _nice_ruler(frame_width_cm / 3)
        ruler_px = ruler_cm / frame_width_cm * width_px
        y = image.shape[0] * 0.92
        axis.plot([width_px * 0.06, width_px * 0.06 + ruler_px], [y, y], color="black", linewidth=3)
        axis.text(width_px * 0.06, y - image.shape[0] * 0.04, f"{ruler_cm:g} cm", fontsize=9)
        axis.set_title(f"elev {view['elevation_deg']:+.0f}°, az {view['azimuth_deg']:.0f}°", fontsize=9)
    for axis in axes:
        axis.axis("off")
    kcal = "kcal: n/a (" + answer["kcal_reason"] + ")" if answer["kcal"] is None else f"{answer['kcal']:.0f} kcal"
    source = answer.get("volume_source", "model")
    interval = answer.get("interval_ml")
    fig.suptitle(
        f"{answer['name']}: {answer['volume_ml']:.0f} mL"
        + (f" ({source})" if source != "model" else "")
        + (f" ({answer['interval_level']:.0%}: {interval[0]:.0f}-{interval[1]:.0f} mL)" if interval else " (no interval)")
        + f" · {kcal} · category {answer['category'] or 'unknown'}"
        + (f" ({answer['category_found']['source']})" if answer.get("category_found") else "")
        + _total_line(answer),
        fontsize=11,
    )
    fig.tight_layout()
    with atomic_path(out_png) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    plt.close(fig)


def _total_line(answer: Mapping) -> str:
    """The figure's line on all the foods of the photo, where it shows several."""
    if "total" not in answer:
        return ""
    total = answer["total"]
    kcal = "" if total["kcal"] is None else f", {total['kcal']:.0f} kcal"
    return f"\nall {len(answer['foods'])} foods of the photo: {total['volume_ml']:.0f} mL{kcal}"


def _nice_ruler(length_cm: float) -> float:
    """A round ruler length (1, 2 or 5 x 10^k cm) no longer than ``length_cm``."""
    exponent = math.floor(math.log10(max(length_cm, 1e-6)))
    for step in (5, 2, 1):
        if step * 10**exponent <= length_cm:
            return step * 10**exponent
    return 10**exponent


PHOTO_SUFFIXES = (".png", ".jpg", ".jpeg", ".heic", ".heif", ".tif", ".tiff", ".webp", ".bmp")


#: ``<name>.side.<ext>`` beside ``<name>.<ext>`` is a side photo of the same food.
SIDE_SUFFIX = ".side"


def _all_photos(folder: str) -> dict[str, str]:
    root = Path(folder)
    if not root.is_dir():
        return {}
    photos = {}
    for path in sorted(root.iterdir()):
        if path.suffix.lower() not in PHOTO_SUFFIXES or path.name.lower().endswith(".mask.png"):
            continue
        name = check_item_id(path.stem, source=str(path))
        if name in photos:
            raise ConfigError(f"two photos named {name!r} in {folder}: {photos[name]} and {path}")
        photos[name] = str(path)
    return photos


def _is_side(name: str, photos: Mapping[str, str]) -> bool:
    return name.endswith(SIDE_SUFFIX) and name[: -len(SIDE_SUFFIX)] in photos


def discover_photos(folder: str) -> dict[str, str]:
    """``{name: path}`` of the photos in ``folder`` to estimate (``<name>.mask.png`` masks are not
    photos, nor ``<name>.side.<ext>`` side photos of another)."""
    photos = _all_photos(folder)
    return {name: path for name, path in photos.items() if not _is_side(name, photos)}


def discover_side_photos(folder: str) -> dict[str, str]:
    """``{name: path}`` of the side photo of each photo ``<name>`` in ``folder`` that has one."""
    photos = _all_photos(folder)
    return {name[: -len(SIDE_SUFFIX)]: path for name, path in photos.items() if _is_side(name, photos)}
