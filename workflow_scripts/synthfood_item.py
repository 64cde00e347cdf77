"""Rule synthfood_item: generate one procedural food and photograph its frames."""

from realscale import logs
from realscale.synthfood.generate import generate_item

log = logs.configure(snakemake.log[0], "synthfood_item")
with logs.reported_errors(log):
    generate_item(
        item_id=snakemake.wildcards.item,
        category=snakemake.params.category,
        foods_table=snakemake.input.foods,
        frame_ids=snakemake.params.frames,
        seed=snakemake.params.seed,
        photo_config=dict(snakemake.params.photo),
        mesh_path=snakemake.output.mesh,
        meta_path=snakemake.output.meta,
        photo_paths=list(snakemake.output.photos),
        mask_paths=list(snakemake.output.masks),
        plate_mask_paths=list(snakemake.output.plate_masks),
        threads=snakemake.threads,
        log=log.info,
    )
