"""Rule train_plate_finder: the plate scorer, fitted on the training items' photos and plate masks."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.find.fit import fit_plates_on_frames, finder_frames
from realscale.io import write_json

log = logs.configure(snakemake.log[0], "train_plate_finder")
with logs.reported_errors(log):
    frames = finder_frames(snakemake.input.item_sheet, snakemake.input.frame_sheet, snakemake.input.shoot, log=log.info)
    write_json(snakemake.output.model, fit_plates_on_frames(frames, snakemake.params.find["plate_l2"], log=log.info))
