"""Rule real_scale_meshes: each test item's reconstruction scaled to metres by cbrt(v_hat)."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from pathlib import Path

from realscale import logs
from realscale.real_scale_mesh import write_real_scale_meshes

log = logs.configure(snakemake.log[0], "real_scale_meshes")
with logs.reported_errors(log):
    meshes = list(snakemake.input.meshes)
    # results/meshes/{recon}/{item}/{frame}.ply -> {output}/{item}.glb
    outs = [str(Path(snakemake.output.meshes) / f"{Path(mesh).parent.name}.glb") for mesh in meshes]
    write_real_scale_meshes(snakemake.input.predictions, meshes, outs, log=log.info)
