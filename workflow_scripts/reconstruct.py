"""Rule reconstruct: one photo + mask -> canonical mesh (.ply) and its V_recon sidecar (.json)."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.reconstruct import reconstruct_params, reconstruct_to_files

log = logs.configure(snakemake.log[0], "reconstruct")
with logs.reported_errors(log):
    params = reconstruct_params(snakemake.params.reconstruct, snakemake.input.get("gt_mesh"))
    sidecar = reconstruct_to_files(
        snakemake.wildcards.recon,
        snakemake.input.photo,
        snakemake.input.mask,
        snakemake.output.mesh,
        snakemake.output.sidecar,
        params,
        item=snakemake.wildcards.get("item") or snakemake.wildcards.get("name"),  # estimates are named photos
        frame=snakemake.wildcards.get("frame", "photo"),
    )
    log.info("V_recon %.4f (%s), %d faces", sidecar["V_recon"], sidecar["volume_method"], sidecar["n_faces"])
