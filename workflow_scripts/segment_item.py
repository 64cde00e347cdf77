"""Rule segment_item: a food mask for every frame of one item."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.segment.boxes import frame_boxes
from realscale.segment.segmenters import segment_frames

log = logs.configure(snakemake.log[0], "segment_item")
with logs.reported_errors(log):
    segment_frames(
        method=snakemake.wildcards.segment,
        item_id=snakemake.wildcards.item,
        frame_ids=snakemake.params.frames,
        photo_paths=list(snakemake.input.photos),
        provided_mask_paths=list(snakemake.input.provided),
        out_paths=list(snakemake.output.masks),
        params={"sam_checkpoint": snakemake.params.sam_checkpoint},
        log=log.info,
        boxes=frame_boxes(snakemake.input.get("meta"), snakemake.params.frames),
    )
