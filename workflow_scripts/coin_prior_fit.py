"""Rule coin_prior_fit: coin_prior's corrections fitted on the training photos, as JSON."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.baselines import write_coin_prior_fit

log = logs.configure(snakemake.log[0], "coin_prior_fit")
with logs.reported_errors(log):
    write_coin_prior_fit(
        snakemake.input.item_sheet,
        snakemake.input.frame_sheet,
        list(snakemake.input.masks),
        snakemake.input.references,
        snakemake.params.recon_frames,
        snakemake.params.seed,
        snakemake.output.fit,
        log=log.info,
        foods_table=snakemake.input.foods,
    )
