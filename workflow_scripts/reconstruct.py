"""Rule reconstruct: one photo + mask -> canonical mesh (.ply) and its V_recon sidecar (.json)."""

from realscale import logs
from realscale.reconstruct import reconstruct_to_files

log = logs.configure(snakemake.log[0], "reconstruct")
with logs.reported_errors(log):
    config = snakemake.params
    params = {
        "command": config.command,
        "mesh_glob": config.mesh_glob,
        "timeout_s": config.timeout_s,
        "cwd": config.command_cwd or None,
        "root": config.external_root,
        "ext": config.external_ext,
    }
    if "gt_mesh" in snakemake.input.keys():
        params["gt_mesh"] = snakemake.input.gt_mesh
    sidecar = reconstruct_to_files(
        snakemake.wildcards.recon,
        snakemake.input.photo,
        snakemake.input.mask,
        snakemake.output.mesh,
        snakemake.output.sidecar,
        params,
        item=snakemake.wildcards.item,
        frame=snakemake.wildcards.frame,
    )
    log.info("V_recon %.4f (%s), %d faces", sidecar["V_recon"], sidecar["volume_method"], sidecar["n_faces"])
