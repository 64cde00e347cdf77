"""Rule estimate_find: the coins and the bank cards in a user's photo, with their scores, in one
process (one load of the encoder)."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.find.cards import CardDetector, find_cards
from realscale.find.coins import CoinDetector, find_coins, load_detector
from realscale.find.embed import crop_embedder
from realscale.io import load_image, write_json

log = logs.configure(snakemake.log[0], "estimate_find")
with logs.reported_errors(log):
    name, photo, embedders = snakemake.wildcards.name, None, {}
    finders = (
        ("coin", CoinDetector, "train_coin_finder", find_coins, snakemake.input.coin_model, snakemake.output.coins),
        ("card", CardDetector, "train_card_finder", find_cards, snakemake.input.card_model, snakemake.output.cards),
    )
    for noun, cls, rule, find, model, out in finders:
        detector, reason = load_detector(model, cls, rule)
        if detector is None:
            log.info("%s: no %s sought: %s", name, noun, reason)
            write_json(out, {f"{noun}s": [], "threshold": None, "reason": reason})
            continue
        photo = load_image(snakemake.input.photo) if photo is None else photo
        encoder = detector.info["encoder"]
        embedders.setdefault(encoder, crop_embedder(encoder))
        found = find(photo, detector, embedders[encoder])
        if found:
            log.info("%s: %s at %s (score %.2f; threshold %.2f)", name, noun, found[0].to_dict()["box"], found[0].score, detector.threshold)
        else:
            log.info("%s: no %s found (threshold %.2f)", name, noun, detector.threshold)
        write_json(out, {f"{noun}s": [c.to_dict() for c in found], "threshold": detector.threshold})
