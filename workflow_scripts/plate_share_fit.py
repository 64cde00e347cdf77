"""Rule plate_share_fit: the plate part's corrections fitted on the estimates' training photos, and
each photo's part held out in the cross-validation's folds."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.foods import load_foods, shape_families
from realscale.plate_share import write_plate_share

log = logs.configure(snakemake.log[0], "plate_share_fit")
with logs.reported_errors(log):
    params = snakemake.params
    write_plate_share(
        snakemake.input.item_sheet,
        snakemake.input.frame_sheet,
        list(snakemake.input.masks),
        params.folds,
        params.fold_seed,
        snakemake.output.fit,
        snakemake.output.held_out,
        seed=params.seed,
        recon_frames_setting=params.recon_frames,
        family_of=shape_families(load_foods(snakemake.input.foods)),
        log=log.info,
    )
