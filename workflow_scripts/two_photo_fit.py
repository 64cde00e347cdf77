"""Rule two_photo_fit: a two-photo baseline (coin_two_view or coin_fill) fitted on the training
items and the interval of its held-out items, as JSON; ``"model": null`` with the reason where
nothing can be fitted."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.baselines import BaselineInputs, NothingToFit, cross_validate_baseline, two_view_fit_on_sheets
from realscale.interval import fit_interval
from realscale.io import write_json

method = snakemake.wildcards.method
log = logs.configure(snakemake.log[0], f"{method}_fit")
with logs.reported_errors(log):
    inputs, params = snakemake.input, snakemake.params
    sheets = (inputs.item_sheet, inputs.frame_sheet)
    baseline_inputs = BaselineInputs.from_paths(mask_paths=list(inputs.masks), foods_table=inputs.foods, references_table=inputs.references)
    try:
        fit = two_view_fit_on_sheets(method, *sheets, baseline_inputs, params.recon_frames, params.seed, log=log.info)
        held_out = cross_validate_baseline(
            method, *sheets, baseline_inputs, params.recon_frames, params.seed, params.folds, params.fold_seed, log=log.info
        )
        fitted = {**fit.to_dict(), "interval": fit_interval(held_out)}
        log.info("%s: interval from %d held-out photos: %s", method, len(held_out), fitted["interval"])
    except NothingToFit as exc:
        fitted = {"method": method, "model": None, "reason": exc.message}
        log.info("%s not fitted: %s; two-photo estimates use the top photo alone", method, exc.message)
    write_json(snakemake.output.fit, fitted)
