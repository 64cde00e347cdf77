"""Rule train_coin_finder: the coin detector, fitted on the training items' photos."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.find.embed import crop_embedder
from realscale.find.fit import fit_coins_on_frames, finder_frames
from realscale.io import write_json

log = logs.configure(snakemake.log[0], "train_coin_finder")
with logs.reported_errors(log):
    settings = snakemake.params.find
    frames = finder_frames(snakemake.input.item_sheet, snakemake.input.frame_sheet, snakemake.input.shoot, log=log.info)
    features = settings["coin_features"]
    embed = crop_embedder(settings["encoder"]) if features != "shape" else None
    fitted = fit_coins_on_frames(frames, embed, settings["coin_l2"], settings["coin_min_found_share"], log=log.info, features=features)
    write_json(snakemake.output.model, {**fitted, "encoder": settings["encoder"]})
