"""Rule photograph_mesh: photograph one staged meshes_csv mesh on the synthfood table scene."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.layout import ItemFiles
from realscale.synthfood.generate import PhotoShoot, photograph_mesh_item

log = logs.configure(snakemake.log[0], "photograph_mesh")
with logs.reported_errors(log):
    photograph_mesh_item(
        dataset="meshes_csv",
        item=dict(snakemake.params.item),
        seed=snakemake.params.seed,
        shoot=PhotoShoot(
            snakemake.params.frames, dict(snakemake.params.photo), snakemake.threads, snakemake.input.references
        ),
        files=ItemFiles.of(snakemake.output, mesh=snakemake.input.mesh),
        sidecar_path=snakemake.input.sidecar,
        log=log.info,
    )
