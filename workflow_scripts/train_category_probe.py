"""Rule train_category_probe: the food-category probe on the training items' photo features, or
on the look of their food masks (find.category_features)."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.find.fit import fit_category_on_looks, fit_category_on_study
from realscale.io import write_json

log = logs.configure(snakemake.log[0], "train_category_probe")
with logs.reported_errors(log):
    settings = snakemake.params.find
    if settings["category_features"] == "look":
        fitted = fit_category_on_looks(snakemake.input.item_sheet, snakemake.input.frame_sheet, settings["category_l2"], log=log.info)
    else:
        fitted = fit_category_on_study(snakemake.input.study, snakemake.input.item_sheet, settings["category_l2"], log=log.info)
    write_json(snakemake.output.model, {**fitted, "encoder": snakemake.wildcards.encoder})
