"""Rule estimate_segment: the food mask of a user's photo."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.estimate import find_plate_mask
from realscale.errors import InputError
from realscale.find.embed import FeatureMaps
from realscale.find.food_box import FoodBoxFinder, find_food_boxes
from realscale.io import image_size, load_image, read_json, write_json
from realscale.segment import box_from_file, save_mask, segment, segment_frames

log = logs.configure(snakemake.log[0], "estimate_segment")
with logs.reported_errors(log):
    name = snakemake.wildcards.name
    inputs, method = snakemake.input, snakemake.params.method
    if method == "learned":  # no mask and no box beside the photo: find the food's box
        fitted = read_json(inputs.food_model, "food finder")
        photo = load_image(inputs.photo)
        foods = find_food_boxes(FeatureMaps(fitted["encoder"])(photo), FoodBoxFinder.from_dict(fitted), photo.shape[:2])
        if not foods:
            raise InputError(
                f"no food was found in the photo of {name!r}: put the food's box ({name}.box.txt) or mask "
                f"({name}.mask.png) beside it in inputs/",
                path=inputs.photo,
            )
        found, others = foods[0], foods[1:]
        box = tuple(round(v) for v in found.box)
        food = {"source": "found", "box": list(box), "score": round(found.score, 3)}
        if others:  # estimated one at a time: the others are listed, and the answer warns
            food["others"] = [{"box": [round(v) for v in f.box], "score": round(f.score, 3)} for f in others]
            log.info("%s: %d more foods found, not estimated: %s", name, len(others), [f["box"] for f in food["others"]])
        try:
            mask = segment("grabcut", inputs.photo, box=box)
            log.info("%s: food found in box %s (score %.2f), masked by GrabCut", name, box, found.score)
        except InputError as exc:  # GrabCut took nothing in the found box: search the photo without it
            mask = segment("grabcut", inputs.photo)
            food.update(segmenter="grabcut", note=f"the found box gave no mask ({exc.message}): GrabCut without a box")
            log.info("%s: %s", name, food["note"])
        save_mask(mask, snakemake.output.mask)
    else:
        box = box_from_file(inputs.get("box"), read_json(inputs.meta)["original_size"], image_size(inputs.photo))
        segment_frames(
            method=method,
            item_id=name,
            frame_ids=["photo"],
            photo_paths=[inputs.photo],
            provided_mask_paths=[inputs.get("given")],
            out_paths=[snakemake.output.mask],
            params={"sam_checkpoint": snakemake.params.sam_checkpoint},
            log=log.info,
            boxes=[box],
        )
        if method == "provided":
            food = {"source": "given", "given": "mask"}
        elif box is not None:
            food = {"source": "given", "given": "box", "box": list(box)}
        else:
            food = {"source": "found", "segmenter": method}
    write_json(snakemake.output.food, food)
    plate = find_plate_mask(inputs.photo, snakemake.output.plate_mask)
    log.info("%s: %s", name, "plate found" if plate else "no plate found")
