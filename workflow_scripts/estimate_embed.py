"""Rule estimate_embed: f(x) of a user's photo and f(r_i) of its renders, with one model load."""

from realscale import logs
from realscale.features import embed_photos, embed_render_dir

log = logs.configure(snakemake.log[0], "estimate_embed")
with logs.reported_errors(log):
    options = dict(
        encoder_name=snakemake.wildcards.encoder,
        weights=snakemake.params.weights or None,
        batch_size=snakemake.params.batch_size,
        threads=snakemake.threads,
    )
    embed_photos([snakemake.input.photo], [snakemake.output.photo], **options)
    embed_render_dir(snakemake.input.views, snakemake.output.renders, **options)
    log.info("embedded %s with %s", snakemake.wildcards.name, snakemake.wildcards.encoder)
