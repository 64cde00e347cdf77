"""Rule train: fit one method of the Real-Scale Module on every training photo x view pair."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.method_study import study_of_job
from realscale.train import train_method

log = logs.configure(snakemake.log[0], "train")
with logs.reported_errors(log):
    method = snakemake.wildcards.method
    study = study_of_job(snakemake.input, snakemake.params, method)
    train_method(
        study,
        method,
        dict(snakemake.params.train),
        snakemake.threads,
        snakemake.output.model,
        snakemake.output.card,
        snakemake.output.train_log,
        card_extra={
            "encoder": snakemake.wildcards.encoder,
            "feature_version": snakemake.params.feature_version,
            "recon": snakemake.wildcards.recon,
            "render": dict(snakemake.params.render),
            "train": dict(snakemake.params.train),
            "model_version": snakemake.params.version,
        },
        log=log.info,
    )
