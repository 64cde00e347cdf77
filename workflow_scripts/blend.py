"""Rule blend: a blended method's predictions from its learned and its reference-object part."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.blend import blend_method

log = logs.configure(snakemake.log[0], "blend")
with logs.reported_errors(log):
    blend_method(
        snakemake.wildcards.method,
        snakemake.input.learned,
        snakemake.input.reference,
        snakemake.output.predictions,
        log=log.info,
    )
