"""Rule embed_photos: f(x) for every photo of one item, saved as one (frames, d) float32 .npy."""

from realscale import logs
from realscale.features import embed_item_photos

log = logs.configure(snakemake.log[0], "embed_photos")
with logs.reported_errors(log):
    embed_item_photos(
        list(snakemake.input.photos),
        snakemake.output.features,
        encoder_name=snakemake.wildcards.encoder,
        weights=snakemake.params.weights or None,
        batch_size=snakemake.params.batch_size,
        threads=snakemake.threads,
    )
    log.info("embedded %d photos with %s -> %s", len(snakemake.input.photos), snakemake.wildcards.encoder, snakemake.output.features)
