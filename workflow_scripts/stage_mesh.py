"""Rule stage_mesh: one adapter item's ground-truth mesh in metres, closed, and its volume."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.adapters.stage import stage_mesh_files

log = logs.configure(snakemake.log[0], "stage_mesh")
with logs.reported_errors(log):
    stage_mesh_files(
        dataset=snakemake.wildcards.dataset,
        item=dict(snakemake.params.item),
        cfg=dict(snakemake.params.cfg),
        mesh_path=snakemake.output.mesh,
        sidecar_path=snakemake.output.sidecar,
        log=log.info,
    )
