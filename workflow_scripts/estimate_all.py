"""Rule estimate_all: estimates/all.csv, one row per photo in inputs/."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.estimate.collect import collect_estimates

log = logs.configure(snakemake.log[0], "estimate_all")
with logs.reported_errors(log):
    collect_estimates(list(snakemake.input.answers), snakemake.output.table)
    log.info("%d estimates", len(snakemake.input.answers))
