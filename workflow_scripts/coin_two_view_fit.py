"""Rule coin_two_view_fit: coin_two_view's ridge fitted on the training items and the interval
of its held-out items, as JSON; ``"model": null`` with the reason where nothing can be fitted."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.baselines import BaselineInputs, NothingToFit, coin_two_view_on_sheets, cross_validate_baseline
from realscale.interval import fit_interval
from realscale.io import write_json

log = logs.configure(snakemake.log[0], "coin_two_view_fit")
with logs.reported_errors(log):
    inputs, params = snakemake.input, snakemake.params
    sheets = (inputs.item_sheet, inputs.frame_sheet)
    try:
        fit = coin_two_view_on_sheets(*sheets, list(inputs.masks), inputs.references, params.recon_frames, params.seed, log=log.info)
        held_out = cross_validate_baseline(
            "coin_two_view", *sheets, BaselineInputs.from_paths(mask_paths=list(inputs.masks), references_table=inputs.references), params.recon_frames, params.seed, params.folds, params.fold_seed,
            log=log.info,
        )
        fitted = {**fit.to_dict(), "interval": fit_interval(held_out)}
        log.info("coin_two_view: interval from %d held-out photos: %s", len(held_out), fitted["interval"])
    except NothingToFit as exc:
        fitted = {"model": None, "reason": exc.message}
        log.info("coin_two_view not fitted: %s; two-photo estimates use the top photo alone", exc.message)
    write_json(snakemake.output.fit, fitted)
