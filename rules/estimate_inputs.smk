"""Input functions of the estimate rules (rules/estimate.smk): the photos of inputs/ and the files beside them."""

import json
from pathlib import Path

from realscale.methods import BLEND_METHODS
from realscale.user_inputs import (
    SIDE_SUFFIX,
    discover_inputs,
    food_unit,
    given_files,
    text_lines,
    unit_parts,
)

ESTIMATE = config["estimate"]
# <name>.side.<ext>: a side photo of <name>'s food, for the two-photo estimate
ESTIMATE_PHOTOS, ESTIMATE_SIDES = discover_inputs("inputs")
# each side photo is prepared, segmented and searched for a coin as a unit of its own
SIDE_UNITS = {f"{name}{SIDE_SUFFIX}": path for name, path in ESTIMATE_SIDES.items()}
ESTIMATE_METHOD = ESTIMATE["method"]
# A blend estimates with its learned part's model, and its reference part's fit on this workflow's
# training photos.
ESTIMATE_MODEL = BLEND_METHODS.get(ESTIMATE_METHOD, (ESTIMATE_METHOD,))[0]
# A photo with a side photo: a two-photo baseline (coin_fill, coin_two_view), or
# pairwise_two_view_coin with a model of its own and coin_two_view's fit
TWO_PHOTO_METHOD = ESTIMATE["two_photo"]["method"]
TWO_PHOTO_FIT = BLEND_METHODS.get(TWO_PHOTO_METHOD, (None, TWO_PHOTO_METHOD))[1]


def estimate_photo(wildcards):
    """The photo in inputs/ of an estimate unit (a photo, or its k-th food: <photo>~<k>)."""
    photo, _ = unit_parts(wildcards.name)
    if photo not in ESTIMATE_PHOTOS and photo not in SIDE_UNITS:
        raise ValueError(
            f"no photo named {photo!r} in inputs/ (found: {sorted(ESTIMATE_PHOTOS)})"
        )
    return ESTIMATE_PHOTOS.get(photo) or SIDE_UNITS[photo]


def estimate_food_inputs(wildcards):
    """The checkpoint estimate_foods's inputs: the prepared photo, a box beside it, the food finder."""
    photo = wildcards.name
    given = given_files(photo)
    inputs = {
        "photo": f"estimates/work/{photo}/photo.png",
        "meta": f"estimates/work/{photo}/photo.json",
    }
    if "box" in given:
        inputs["box"] = given["box"]
    if "mask" not in given and ESTIMATE["segment"] == "learned":
        inputs["food_model"] = "results/models/find/food.json"
    return inputs


def estimate_mask_inputs(wildcards):
    photo, _ = unit_parts(wildcards.name)
    inputs = {
        "photo": f"estimates/work/{wildcards.name}/photo.png",
        "foods": f"estimates/work/{photo}/foods.json",
        "plate_model": "results/models/find/plates.json",
    }
    given = given_files(photo)
    if "mask" in given:
        inputs["given"] = given["mask"]
    return inputs


def estimate_segmenter(wildcards):
    """The given mask; else a given box prompts GrabCut; else estimate.segment."""
    photo, _ = unit_parts(wildcards.name)
    given = given_files(photo)
    if "mask" in given:
        return "provided"
    if ESTIMATE["segment"] == "learned" and "box" in given:
        return "grabcut"
    return ESTIMATE["segment"]


def photo_food_count(photo):
    """How many foods ``photo`` shows: one per line of a given box file, one for a given mask or a
    segmenter; else as many as the food finder finds (the checkpoint estimate_foods runs first).
    """
    given = given_files(photo)
    if "mask" in given:
        return 1
    if "box" in given:
        return max(1, len(text_lines(given["box"])))
    if ESTIMATE["segment"] != "learned":
        return 1
    foods = checkpoints.estimate_foods.get(name=photo).output.foods
    with open(foods) as handle:
        return len(json.load(handle)["foods"])


def estimate_model_files(method=ESTIMATE_MODEL, model_dir=ESTIMATE["model_dir"]):
    """The model used for estimates (estimate.method): estimate.model_dir, else the one this workflow
    trains for them (estimate.own_model, with estimate.train's settings), else the main job's.
    """
    own = "for_estimates/" if ESTIMATE["own_model"] else ""
    folder = model_dir or f"results/models/{ENCODER}/{RECON}/{own}{method}"
    return {"model": f"{folder}/model.pt", "card": f"{folder}/model.json"}


def estimate_scope():
    """Whose held-out photos calibrate the interval: the estimates' own model's, or the main job's."""
    return "for_estimates" if ESTIMATE["own_model"] else "main"


def plate_share_on():
    """Whether an estimate without a reference object blends the plate part (estimate.plate_share):
    only the estimates' own model's blend, whose interval is calibrated with that part.
    """
    return (
        ESTIMATE["plate_share"]
        and ESTIMATE["own_model"]
        and not ESTIMATE["model_dir"]
        and ESTIMATE_METHOD in BLEND_METHODS
    )


def two_view_inputs(photo):
    """The side photo's mask and coin, and the two-photo baseline's fit (and interval), of a
    two-photo estimate; a blend's learned model and its interval beside them."""
    side = f"{photo}{SIDE_SUFFIX}"
    inputs = {
        "side_photo": f"estimates/work/{side}/photo.png",
        "side_meta": f"estimates/work/{side}/photo.json",
        "side_mask": f"estimates/work/{side}/mask.png",
        "two_view_fit": f"results/models/reference/{TWO_PHOTO_FIT}.json",
    }
    if TWO_PHOTO_METHOD in BLEND_METHODS:  # a blend with a learned two-view model
        learned = BLEND_METHODS[TWO_PHOTO_METHOD][0]
        files = estimate_model_files(learned, model_dir="")
        inputs["two_view_model"], inputs["two_view_card"] = (
            files["model"],
            files["card"],
        )
        inputs["two_view_interval"] = (
            f"results/intervals/{ENCODER}/{RECON}/{estimate_scope()}/{TWO_PHOTO_METHOD}.json"
        )
    ref_file = given_files(side).get("ref")
    if ref_file:
        inputs["side_ref_file"] = ref_file
    else:
        inputs["side_coins"] = f"estimates/work/{side}/coins.json"
    return inputs


def estimate_interval_file():
    """The interval's calibration of the estimates' model (rule calibrate_interval); for a model
    of estimate.model_dir, its folder's interval.json where it has one."""
    if ESTIMATE["model_dir"]:
        path = Path(ESTIMATE["model_dir"]) / "interval.json"
        return {"interval": str(path)} if path.is_file() else {}
    return {
        "interval": f"results/intervals/{ENCODER}/{RECON}/{estimate_scope()}/{ESTIMATE_METHOD}.json"
    }


def estimate_inputs(wildcards):
    photo, index = unit_parts(wildcards.name)
    unit = f"estimates/work/{wildcards.name}"
    work = f"{unit}/{RECON}"
    inputs = {
        "photo": f"{unit}/photo.png",
        "meta": f"{unit}/photo.json",
        "mask": f"{unit}/mask.png",
        "plate_mask": f"{unit}/plate_mask.png",
        "food": f"{unit}/food.json",
        "references": DATASET["reference_objects"],
        "mesh": f"{work}/mesh.ply",
        "sidecar": f"{work}/mesh.json",
        "renders": f"{work}/renders",
        "photo_feature": f"{work}/{ENCODER}/photo.npy",
        "render_feature": f"{work}/{ENCODER}/renders.npy",
        "foods": DATASET["synthfood"]["foods_table"],
        **estimate_model_files(),
        **estimate_interval_file(),
    }
    given = given_files(photo)
    # <photo>.txt names its foods, one line each; a food without a line is guessed by the probe
    if "category" in given:
        inputs["category_file"] = given["category"]
    if len(text_lines(given.get("category"))) < index:
        inputs["category_probe"] = (
            f"results/models/find/{ENCODER}/{RECON}/category.json"
        )
    if "ref" in given:
        inputs["ref_file"] = given["ref"]
    else:  # the coin and card detectors look for one, once per photo
        inputs["coins"] = f"estimates/work/{photo}/coins.json"
        inputs["cards"] = f"estimates/work/{photo}/cards.json"
    if index == 1:
        # a side photo of the food: estimate.two_photo.method
        if photo in ESTIMATE_SIDES:
            inputs.update(two_view_inputs(photo))
        # the first food's answer lists the photo's other foods
        inputs["others"] = [
            f"estimates/{food_unit(photo, k)}.json"
            for k in range(2, photo_food_count(photo) + 1)
        ]
    # a blend's reference part, used where a coin is given or found
    if ESTIMATE_METHOD in BLEND_METHODS:
        inputs["reference_fit"] = (
            f"results/models/reference/{BLEND_METHODS[ESTIMATE_METHOD][1]}.json"
        )
    if plate_share_on():  # where no reference object is found
        inputs["plate_fit"] = "results/models/reference/plate_share.json"
    return inputs
