"""Rule embed_item: f(x) of one item's photos and f(r_i) of its render sets, with one model load."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.features import Encoding, embed_item

log = logs.configure(snakemake.log[0], "embed_item")
with logs.reported_errors(log):
    recons = list(snakemake.params.recons)
    embed_item(
        list(snakemake.input.photos),
        {recon: list(snakemake.input[f"renders_{recon}"]) for recon in recons},
        snakemake.output.photos,
        {recon: snakemake.output[f"renders_{recon}"] for recon in recons},
        Encoding(
            snakemake.wildcards.encoder,
            weights=snakemake.params.weights or None,
            batch_size=snakemake.params.batch_size,
            threads=snakemake.threads,
            onnx=snakemake.input.get("onnx"),
        ),
    )
    log.info(
        "%s: embedded %d photos and the renders of %s with %s",
        snakemake.wildcards.item, len(snakemake.input.photos), ", ".join(recons), snakemake.wildcards.encoder,
    )
