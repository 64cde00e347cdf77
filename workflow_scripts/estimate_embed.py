"""Rule estimate_embed: f(x) of a user's photo and f(r_i) of its renders, with one model load."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.features import Encoding, embed_photos, embed_render_dir

log = logs.configure(snakemake.log[0], "estimate_embed")
with logs.reported_errors(log):
    encoding = Encoding(
        snakemake.wildcards.encoder,
        weights=snakemake.params.weights or None,
        batch_size=snakemake.params.batch_size,
        threads=snakemake.threads,
        onnx=snakemake.input.get("onnx"),
    )
    embed_photos([snakemake.input.photo], [snakemake.output.photo], encoding)
    embed_render_dir(snakemake.input.views, snakemake.output.renders, encoding)
    log.info("embedded %s with %s", snakemake.wildcards.name, snakemake.wildcards.encoder)
