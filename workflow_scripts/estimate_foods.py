"""Checkpoint estimate_foods: the foods of a user's photo, each later estimated on its own."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.errors import InputError
from realscale.find.category import CategoryProbe
from realscale.find.embed import FeatureMaps
from realscale.find.food import box_category_guess, found_foods
from realscale.find.food_box import FoodBoxFinder, find_food_boxes
from realscale.io import image_size, load_image, read_json, write_json
from realscale.segment.boxes import boxes_from_file

log = logs.configure(snakemake.log[0], "estimate_foods")
with logs.reported_errors(log):
    name, inputs, method = snakemake.wildcards.name, snakemake.input, snakemake.params.method
    boxes = boxes_from_file(inputs.get("box"), read_json(inputs.meta)["original_size"], image_size(inputs.photo))
    features = finder = probe = None
    if "food_model" in inputs.keys():  # the food finder: its boxes, and each box's category
        fitted = read_json(inputs.food_model, "food finder")
        finder = FoodBoxFinder.from_dict(fitted)
        category = fitted.get("category") or {}
        probe = CategoryProbe.from_dict(category) if category.get("model") else None
        photo = load_image(inputs.photo)
        features = FeatureMaps(fitted["encoder"])(photo)
    if method == "provided":
        foods = [{"source": "given", "given": "mask"}]
    elif boxes:  # one food per line of <name>.box.txt
        foods = [{"source": "given", "given": "box", "box": list(box)} for box in boxes]
        for food in foods if probe is not None else ():
            food["category_guess"] = box_category_guess(probe, features, food["box"], photo.shape[:2])
    elif method == "learned":
        foods = found_foods(find_food_boxes(features, finder, photo.shape[:2]), probe, features, photo.shape[:2])
        if not foods:
            raise InputError(
                f"no food was found in the photo of {name!r}: put the food's box ({name}.box.txt) or mask "
                f"({name}.mask.png) beside it in inputs/",
                path=inputs.photo,
            )
    else:  # the segmenter finds the food itself
        foods = [{"source": "found", "segmenter": method}]
    for k, food in enumerate(foods, start=1):
        guess = (food.get("category_guess") or {}).get("category", "")
        log.info("%s: food %d/%d %s%s", name, k, len(foods), food.get("box") or food.get("given") or method, f" ({guess})" if guess else "")
    write_json(snakemake.output.foods, {"photo": name, "foods": foods})
