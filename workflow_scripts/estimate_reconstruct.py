"""Rule estimate_reconstruct: a user's photo + mask -> canonical mesh and V_recon sidecar."""

from realscale import logs
from realscale.reconstruct import reconstruct_to_files
from realscale.stages import reconstruct_params

log = logs.configure(snakemake.log[0], "estimate_reconstruct")
with logs.reported_errors(log):
    params = reconstruct_params(snakemake.params.reconstruct, snakemake.input.get("gt_mesh"))
    sidecar = reconstruct_to_files(
        snakemake.wildcards.recon,
        snakemake.input.photo,
        snakemake.input.mask,
        snakemake.output.mesh,
        snakemake.output.sidecar,
        params,
        item=snakemake.wildcards.name,
        frame="photo",
    )
    log.info("V_recon %.4f (%s)", sidecar["V_recon"], sidecar["volume_method"])
