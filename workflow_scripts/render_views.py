"""Rule render_views: render every view of one canonical mesh in a single Blender session."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.render import render_mesh_views

log = logs.configure(snakemake.log[0], "render_views")
with logs.reported_errors(log):
    render_mesh_views(
        mesh_path=snakemake.input.mesh,
        out_dir=snakemake.output.views,
        render_config=dict(snakemake.params.render),
        threads=snakemake.threads,
        log=log.info,
    )
