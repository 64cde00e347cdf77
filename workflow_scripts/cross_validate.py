"""Rule cross_validate: k-fold CV of one learned method's train settings on the training items."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.cross_validate import cross_validate
from realscale.evaluate import cv_summary, cv_summary_line
from realscale.io import write_csv, write_json
from realscale.render import inference_view_indices
from realscale.method_study import study_of_job

log = logs.configure(snakemake.log[0], "cross_validate")
with logs.reported_errors(log):
    method = snakemake.wildcards.method
    settings = dict(snakemake.params.train)
    study = study_of_job(snakemake.input, snakemake.params, method)
    predictions = cross_validate(
        study,
        method,
        settings,
        snakemake.threads,
        snakemake.params.folds,
        inference_view_indices(snakemake.params.render, snakemake.params.views),
        feature_stats=snakemake.params.feature_stats,
        seed=snakemake.params.seed,
        log=log.info,
    )
    summary = cv_summary(predictions, method, settings, snakemake.params.folds)
    log.info(cv_summary_line(summary))
    write_csv(snakemake.output.predictions, predictions)
    write_json(snakemake.output.summary, summary)
