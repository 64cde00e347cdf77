"""Rule estimate_find: the coins in a user's photo, with their scores."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.find.coins import CoinDetector, find_coins
from realscale.find.embed import crop_embedder
from realscale.io import load_image, read_json, write_json

log = logs.configure(snakemake.log[0], "estimate_find")
with logs.reported_errors(log):
    fitted = read_json(snakemake.input.coin_model, "coin detector")
    name = snakemake.wildcards.name
    if fitted["model"] is None:
        log.info("%s: no coin sought: %s", name, fitted["reason"])
        write_json(snakemake.output.coins, {"coins": [], "threshold": None, "reason": fitted["reason"]})
    else:
        detector = CoinDetector.from_dict(fitted)
        coins = find_coins(load_image(snakemake.input.photo), detector, crop_embedder(fitted["encoder"]))
        if coins:
            log.info("%s: coin at %s (score %.2f; threshold %.2f)", name, coins[0].to_dict()["box"], coins[0].score, detector.threshold)
        else:
            log.info("%s: no coin found (threshold %.2f)", name, detector.threshold)
        write_json(snakemake.output.coins, {"coins": [c.to_dict() for c in coins], "threshold": detector.threshold})
