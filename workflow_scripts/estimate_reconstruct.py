"""Rule estimate_reconstruct: a user's photo + mask -> canonical mesh and V_recon sidecar."""

from realscale import logs
from realscale.reconstruct import reconstruct_to_files

log = logs.configure(snakemake.log[0], "estimate_reconstruct")
with logs.reported_errors(log):
    config = snakemake.params
    params = {
        "command": config.command,
        "mesh_glob": config.mesh_glob,
        "timeout_s": config.timeout_s,
        "cwd": config.command_cwd or None,
    }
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
