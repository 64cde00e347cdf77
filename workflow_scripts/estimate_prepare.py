"""Rule estimate_prepare: decode (and if huge, downscale) a user's photo."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.estimate.prepare import prepare_photo
from realscale.io import write_json

log = logs.configure(snakemake.log[0], "estimate_prepare")
with logs.reported_errors(log):
    meta = prepare_photo(snakemake.input.photo, snakemake.output.photo, log=log.info)
    write_json(snakemake.output.meta, meta)
