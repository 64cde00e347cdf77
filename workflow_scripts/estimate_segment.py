"""Rule estimate_segment: the food mask of a user's photo."""

from realscale import logs
from realscale.segment import segment_to_file

log = logs.configure(snakemake.log[0], "estimate_segment")
with logs.reported_errors(log):
    given = snakemake.input.get("given")
    extra = {"checkpoint": snakemake.params.sam_checkpoint} if snakemake.params.sam_checkpoint else {}
    stats = segment_to_file(
        snakemake.params.method,
        snakemake.input.photo,
        snakemake.output.mask,
        provided_mask=given,
        params=extra,
        item=snakemake.wildcards.name,
    )
    log.info("%s mask covers %.1f%% of the photo", snakemake.params.method, 100 * stats["foreground_fraction"])
