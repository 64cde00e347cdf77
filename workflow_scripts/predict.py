"""Rule predict: v_hat (mean over m views), V_est_ml = v_hat * V_recon for every test photo."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.predict import predict_method
from realscale.render import inference_view_indices
from realscale.method_study import study_of_job

log = logs.configure(snakemake.log[0], "predict")
with logs.reported_errors(log):
    study = study_of_job(snakemake.input, snakemake.params, snakemake.wildcards.method)
    views = inference_view_indices(snakemake.params.render, snakemake.params.views)
    predict_method(
        study,
        snakemake.input.model,
        views,
        snakemake.output.predictions,
        log=log.info,
        feature_stats=snakemake.params.feature_stats,
    )
