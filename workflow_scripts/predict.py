"""Rule predict: v_hat (mean over m views), V_est_ml = v_hat * V_recon for every test photo."""

from realscale import logs
from _study import study_from_rule
from realscale.pipeline import predict_method
from realscale.stages import inference_view_indices

log = logs.configure(snakemake.log[0], "predict")
with logs.reported_errors(log):
    study = study_from_rule(snakemake, snakemake.wildcards.method)
    views = inference_view_indices(snakemake.params.render, snakemake.params.views)
    predict_method(study, snakemake.input.model, views, snakemake.output.predictions, log=log.info)
