"""Rule estimate_segment: the food mask of a user's photo."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.estimate import find_plate_mask
from realscale.find.embed import FeatureMaps
from realscale.find.segmenter import FoodSegmenter, segment_food
from realscale.io import image_size, load_image, read_json
from realscale.segment import box_from_file, save_mask, segment_frames, validate_mask

log = logs.configure(snakemake.log[0], "estimate_segment")
with logs.reported_errors(log):
    name = snakemake.wildcards.name
    if snakemake.params.method == "learned":  # no mask and no box beside the photo
        fitted = read_json(snakemake.input.food_model, "food segmenter")
        mask, score = segment_food(load_image(snakemake.input.photo), FoodSegmenter.from_dict(fitted), FeatureMaps(fitted["encoder"]))
        save_mask(validate_mask(mask, snakemake.input.photo), snakemake.output.mask)
        log.info("%s: learned food mask, %.1f%% of the photo, score %.2f", name, 100 * mask.mean(), score)
    else:
        segment_frames(
            method=snakemake.params.method,
            item_id=name,
            frame_ids=["photo"],
            photo_paths=[snakemake.input.photo],
            provided_mask_paths=[snakemake.input.get("given")],
            out_paths=[snakemake.output.mask],
            params={"sam_checkpoint": snakemake.params.sam_checkpoint},
            log=log.info,
            boxes=[
                box_from_file(
                    snakemake.input.get("box"),
                    read_json(snakemake.input.meta)["original_size"],
                    image_size(snakemake.input.photo),
                )
            ],
        )
    found = find_plate_mask(snakemake.input.photo, snakemake.output.plate_mask)
    log.info("%s: %s", name, "plate found" if found else "no plate found")
