"""Rule train_food_finder: the food finder of a bare photo (cell scorer and box regression), fitted on the training items."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.find.embed import FeatureMaps
from realscale.find.fit import fit_food_on_frames, training_frames
from realscale.io import write_json

log = logs.configure(snakemake.log[0], "train_food_finder")
with logs.reported_errors(log):
    settings = snakemake.params.find
    frames = training_frames(snakemake.input.item_sheet, snakemake.input.frame_sheet)
    fitted = fit_food_on_frames(
        frames, FeatureMaps(settings["encoder"]), settings["food_l2"], snakemake.params.seed, settings["category_l2"], log=log.info
    )
    write_json(snakemake.output.model, {**fitted, "encoder": settings["encoder"]})
