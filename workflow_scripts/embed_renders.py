"""Rule embed_renders: f(r_i) for the m views of one mesh, saved as an (m, d) float32 .npy."""

from realscale import logs
from realscale.features import embed_render_dir

log = logs.configure(snakemake.log[0], "embed_renders")
with logs.reported_errors(log):
    embed_render_dir(
        snakemake.input.views,
        snakemake.output.features,
        encoder_name=snakemake.wildcards.encoder,
        weights=snakemake.params.weights or None,
        batch_size=snakemake.params.batch_size,
        threads=snakemake.threads,
    )
    log.info("embedded with %s -> %s", snakemake.wildcards.encoder, ", ".join(map(str, snakemake.output)))
