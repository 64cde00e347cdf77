"""Rule cross_validate_baseline: k-fold CV of one baseline on the training items, in the learned methods' folds."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.baselines import BaselineInputs, cross_validate_baseline
from realscale.evaluate import cv_summary, cv_summary_line
from realscale.io import write_csv, write_json

log = logs.configure(snakemake.log[0], "cross_validate_baseline")
with logs.reported_errors(log):
    method = snakemake.wildcards.method
    predictions = cross_validate_baseline(
        method,
        snakemake.input.item_sheet,
        snakemake.input.frame_sheet,
        BaselineInputs.of_job(snakemake.input),
        snakemake.params.recon_frames,
        snakemake.params.seed,
        snakemake.params.folds,
        snakemake.params.fold_seed,
        log=log.info,
    )
    summary = cv_summary(predictions, method, {"fold_seed": snakemake.params.fold_seed}, snakemake.params.folds)
    log.info(cv_summary_line(summary))
    write_csv(snakemake.output.predictions, predictions)
    write_json(snakemake.output.summary, summary)
