"""Rule predict: v_hat (mean over m views), V_est_ml = v_hat * V_recon for every test photo."""

from realscale import logs
from realscale.pipeline import load_study, predict_method
from realscale.stages import inference_view_indices

log = logs.configure(snakemake.log[0], "predict")
with logs.reported_errors(log):
    study = load_study(
        snakemake.input.item_sheet,
        snakemake.input.frame_sheet,
        list(snakemake.input.photo_features),
        list(snakemake.input.render_features),
        list(snakemake.input.sidecars),
        list(snakemake.input.masks),
        snakemake.params.recon_frames,
        snakemake.params.seed,
        snakemake.wildcards.method,
    )
    views = inference_view_indices(snakemake.params.render, snakemake.params.views)
    predict_method(study, snakemake.input.model, views, snakemake.output.predictions, log=log.info)
