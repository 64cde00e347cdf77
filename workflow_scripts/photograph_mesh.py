"""Rule photograph_mesh: photograph one staged meshes_csv mesh on the synthfood table scene."""

from realscale import logs
from realscale.adapters.stage import photograph_mesh_item

log = logs.configure(snakemake.log[0], "photograph_mesh")
with logs.reported_errors(log):
    photograph_mesh_item(
        dataset="meshes_csv",
        item=dict(snakemake.params.item),
        frame_ids=snakemake.params.frames,
        seed=snakemake.params.seed,
        photo_config=dict(snakemake.params.photo),
        mesh_path=snakemake.input.mesh,
        sidecar_path=snakemake.input.sidecar,
        meta_path=snakemake.output.meta,
        photo_paths=list(snakemake.output.photos),
        mask_paths=list(snakemake.output.masks),
        plate_mask_paths=list(snakemake.output.plate_masks),
        threads=snakemake.threads,
        log=log.info,
    )
