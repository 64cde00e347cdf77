"""Rule train_card_finder: the bank-card detector, fitted on the training items' photos."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.find.embed import crop_embedder
from realscale.find.fit import fit_cards_on_frames, finder_frames
from realscale.io import write_json
from realscale.references import load_references

log = logs.configure(snakemake.log[0], "train_card_finder")
with logs.reported_errors(log):
    settings = snakemake.params.find
    frames = finder_frames(snakemake.input.item_sheet, snakemake.input.frame_sheet, snakemake.input.shoot, log=log.info)
    references = load_references(snakemake.input.references)
    fitted = fit_cards_on_frames(frames, crop_embedder(settings["encoder"]), references, settings["card_l2"], log=log.info)
    write_json(snakemake.output.model, {**fitted, "encoder": settings["encoder"]})
