"""Rule baseline: a non-learned method's predictions (dataset/category mean, typical portion, coin, plate prior)."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.baselines import run_baseline

log = logs.configure(snakemake.log[0], "baseline")
with logs.reported_errors(log):
    run_baseline(
        snakemake.wildcards.method,
        snakemake.input.item_sheet,
        snakemake.input.frame_sheet,
        list(snakemake.input.sidecars),
        snakemake.params.recon_frames,
        snakemake.params.seed,
        snakemake.output.predictions,
        log=log.info,
        mask_paths=list(snakemake.input.get("masks", [])),
        foods_table=snakemake.input.foods,
        references_table=snakemake.input.references,
    )
