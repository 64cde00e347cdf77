"""Rule estimate_segment: the food mask of a user's photo."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.estimate import find_plate_mask
from realscale.io import image_size, read_json
from realscale.segment import box_from_file, segment_frames

log = logs.configure(snakemake.log[0], "estimate_segment")
with logs.reported_errors(log):
    segment_frames(
        method=snakemake.params.method,
        item_id=snakemake.wildcards.name,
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
    log.info("%s: %s", snakemake.wildcards.name, "plate found" if found else "no plate found")
