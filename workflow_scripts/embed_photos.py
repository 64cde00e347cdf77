"""Rule embed_photos: f(x) for every photo of one item, each saved as a (d,) float32 .npy."""

from realscale import logs
from realscale.features import embed_photos

log = logs.configure(snakemake.log[0], "embed_photos")
with logs.reported_errors(log):
    embed_photos(
        list(snakemake.input.photos),
        list(snakemake.output.features),
        encoder_name=snakemake.wildcards.encoder,
        weights=snakemake.params.weights or None,
        batch_size=snakemake.params.batch_size,
        threads=snakemake.threads,
    )
    log.info("embedded with %s -> %s", snakemake.wildcards.encoder, ", ".join(map(str, snakemake.output)))
