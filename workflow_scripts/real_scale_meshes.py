"""Rule real_scale_meshes: each test item's reconstruction scaled to metres by cbrt(v_hat)."""

from realscale import logs
from realscale.pipeline import write_real_scale_meshes

log = logs.configure(snakemake.log[0], "real_scale_meshes")
with logs.reported_errors(log):
    write_real_scale_meshes(
        snakemake.input.predictions, list(snakemake.input.meshes), list(snakemake.output.meshes), log=log.info
    )
