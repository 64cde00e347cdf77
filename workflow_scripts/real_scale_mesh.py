"""Rule real_scale_mesh: one test item's reconstruction scaled to metres by cbrt(v_hat)."""

from realscale import logs
from realscale.pipeline import write_real_scale_meshes

log = logs.configure(snakemake.log[0], "real_scale_mesh")
with logs.reported_errors(log):
    write_real_scale_meshes(snakemake.input.predictions, [snakemake.input.mesh], [snakemake.output.mesh], log=log.info)
