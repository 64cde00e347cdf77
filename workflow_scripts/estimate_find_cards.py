"""Rule estimate_find_cards: the bank cards in a user's photo, with their scores."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.find.cards import find_cards, load_card_detector
from realscale.find.embed import crop_embedder
from realscale.io import load_image, write_json

log = logs.configure(snakemake.log[0], "estimate_find_cards")
with logs.reported_errors(log):
    detector, reason = load_card_detector(snakemake.input.card_model)
    name = snakemake.wildcards.name
    if detector is None:
        log.info("%s: no card sought: %s", name, reason)
        write_json(snakemake.output.cards, {"cards": [], "threshold": None, "reason": reason})
    else:
        cards = find_cards(load_image(snakemake.input.photo), detector, crop_embedder(detector.info["encoder"]))
        if cards:
            log.info("%s: card at %s (score %.2f; threshold %.2f)", name, cards[0].to_dict()["box"], cards[0].score, detector.threshold)
        else:
            log.info("%s: no card found (threshold %.2f)", name, detector.threshold)
        write_json(snakemake.output.cards, {"cards": [c.to_dict() for c in cards], "threshold": detector.threshold})
