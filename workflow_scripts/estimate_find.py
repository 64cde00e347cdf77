"""Rule estimate_find: the coins and the bank cards in a user's photo, with their scores, in one
process (one load of the encoder). The coins' file also lists the best discs whatever their
score (``candidates``), from a detector not trusted on its own too: a two-photo estimate may
cross-check them against the other photo's coin (``realscale.two_view.paired_references``)."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.find.cards import CardDetector, find_cards
from realscale.find.coins import CoinDetector, coin_candidates, load_detector, load_gated_detector
from realscale.find.embed import crop_embedder
from realscale.io import load_image, write_json

log = logs.configure(snakemake.log[0], "estimate_find")
with logs.reported_errors(log):
    name, embedders = snakemake.wildcards.name, {}
    photo = load_image(snakemake.input.photo)

    def embedder(detector):
        if getattr(detector, "features", "") == "shape":  # a disc's shape needs no encoder
            return None
        encoder = detector.info["encoder"]
        if encoder not in embedders:  # loaded once for both finders
            embedders[encoder] = crop_embedder(encoder)
        return embedders[encoder]

    def report(noun, detector, found):
        if found:
            log.info("%s: %s at %s (score %.2f; threshold %.2f)", name, noun, found[0].to_dict()["box"], found[0].score, detector.threshold)
        else:
            log.info("%s: no %s found (threshold %.2f)", name, noun, detector.threshold)

    detector, reason = load_detector(snakemake.input.coin_model, CoinDetector, "train_coin_finder")
    scorer = detector or load_gated_detector(snakemake.input.coin_model)
    candidates = coin_candidates(photo, scorer, embedder(scorer)) if scorer else []
    coins = {"candidates": [c.to_dict() for c in candidates]}
    if detector is None:
        log.info("%s: no coin sought: %s", name, reason)
        coins.update({"coins": [], "threshold": None, "reason": reason})
    else:
        found = [c for c in candidates if c.score >= detector.threshold]
        report("coin", detector, found)
        coins.update({"coins": [c.to_dict() for c in found], "threshold": detector.threshold})
    write_json(snakemake.output.coins, coins)

    cards, reason = load_detector(snakemake.input.card_model, CardDetector, "train_card_finder")
    if cards is None:
        log.info("%s: no card sought: %s", name, reason)
        write_json(snakemake.output.cards, {"cards": [], "threshold": None, "reason": reason})
    else:
        found = find_cards(photo, cards, embedder(cards))
        report("card", cards, found)
        write_json(snakemake.output.cards, {"cards": [c.to_dict() for c in found], "threshold": cards.threshold})
