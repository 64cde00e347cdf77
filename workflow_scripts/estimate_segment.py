"""Rule estimate_segment: the food mask of one food of a user's photo, and the photo's plate."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.errors import InputError
from realscale.find.plates import load_plate_scorer, write_plate_mask
from realscale.find.food import food_entry
from realscale.io import read_json, write_json
from realscale.segment.masks import save_mask
from realscale.segment.segmenters import segment, segment_frames

log = logs.configure(snakemake.log[0], "estimate_segment")
with logs.reported_errors(log):
    unit, inputs, method = snakemake.wildcards.name, snakemake.input, snakemake.params.method
    food = food_entry(read_json(inputs.foods, "the photo's foods"), unit, inputs.foods)
    box = tuple(food["box"]) if food.get("box") else None
    # without a box, GrabCut masks the food on the plate that the estimate reports
    plates = load_plate_scorer(inputs.plate_model)
    choice = {"choose_plate": plates.choose} if plates is not None else {}
    if food["source"] == "found" and box is not None:  # the food finder's box prompts GrabCut
        try:
            mask = segment("grabcut", inputs.photo, box=box)
            log.info("%s: food %d/%d in box %s (score %.2f), masked by GrabCut", unit, food["index"], food["of"], box, food["score"])
        except InputError as exc:  # GrabCut took nothing in the found box: search the photo without it
            mask = segment("grabcut", inputs.photo, params=choice)
            food.update(segmenter="grabcut", note=f"the found box gave no mask ({exc.message}): GrabCut without a box")
            log.info("%s: %s", unit, food["note"])
        save_mask(mask, snakemake.output.mask)
    else:  # a given mask or box, or a segmenter that finds the food itself
        segment_frames(
            method="grabcut" if method == "learned" else method,
            item_id=unit,
            frame_ids=["photo"],
            photo_paths=[inputs.photo],
            provided_mask_paths=[inputs.get("given")],
            out_paths=[snakemake.output.mask],
            params={"sam_checkpoint": snakemake.params.sam_checkpoint, **choice},
            log=log.info,
            boxes=[box],
        )
    food["plate"] = write_plate_mask(inputs.photo, snakemake.output.plate_mask, plates)
    score = food["plate"]["score"]
    log.info("%s: %s%s", unit, "plate found" if food["plate"]["found"] else "no plate found",
             "" if score is None else f" (best candidate's score {score:.2f}, threshold {food['plate']['threshold']:.2f})")
    write_json(snakemake.output.food, food)
