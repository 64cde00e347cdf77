"""The coin detector by what it scores a disc on (``find.coin_features``), fitted on a run's
training photos and measured on real ECUSTFD photos that no run trains on.

    python benchmarks/bench_coins.py --run RUN --ecustfd ROOT [--split trainval] [--photos 80] [--kinds shape,embedding]

RUN is a finished workflow folder (the main job's, for the embedded default): each kind of
detector is fitted on its training photos as rule ``train_coin_finder`` fits it, with
``find.coin_l2`` given by ``--l2`` (one per kind). The photos are a seeded sample of the later
shots (``--min-shot``) of the split's items, top and side views, each showing ECUSTFD's coin:

- top-1 right: the best scoring disc is the coin (IoU >= 0.5 with the annotated box);
- found: the detector reports a coin and it is the coin;
- wrong: it reports a coin that is not (a wrong scale, where an estimate would use it);
- on its own photos: the share of its training photos with a coin in which it finds it.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "workflow_scripts"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_bare_photo import unseen_top_photos  # noqa: E402
from bench_find import annotated_boxes  # noqa: E402
from realscale.find.coins import CoinDetector, box_iou, find_coins, photo_proposals  # noqa: E402
from realscale.find.embed import crop_embedder  # noqa: E402
from realscale.find.fit import fit_coins_on_frames, training_frames  # noqa: E402
from realscale.io import load_image  # noqa: E402


def real_photos(root: Path, split: str, min_shot: int, photos: int, seed: int) -> list[tuple[np.ndarray, list[float]]]:
    """(photo, coin box) of a seeded sample of the split's later top and side shots."""
    stems = [stem for view in ("t", "s") for stem in unseen_top_photos(root, min_shot, view, split).values()]
    rng = np.random.default_rng(seed)
    picked = sorted(rng.choice(sorted(stems), size=min(photos, len(stems)), replace=False))
    out = []
    for stem in picked:
        coin = annotated_boxes(root / "Annotations" / f"{stem}.xml").get("coin")
        if coin:
            out.append((load_image(root / "JPEGImages" / f"{stem}.JPG", mode="RGB"), coin[0]))
    return out


def measure(detector: CoinDetector, embed, photos) -> dict:
    top1, found, wrong = [], [], []
    for photo, box in photos:
        proposals = photo_proposals(photo, embed, box, detector.features)
        scores = detector.scores(proposals.features) if len(proposals.features) else np.zeros(0)
        top1.append(bool(len(scores)) and bool(proposals.matches[int(np.argmax(scores))]))
        coins = find_coins(photo, detector, embed, keep=1)
        on = bool(coins) and box_iou(box, np.array([coins[0].box]))[0] >= 0.5
        found.append(on)
        wrong.append(bool(coins) and not on)
    return {"top-1 right": np.mean(top1), "found": np.mean(found), "wrong": np.mean(wrong)}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", type=Path, required=True)
    parser.add_argument("--ecustfd", type=Path, required=True)
    parser.add_argument("--split", default="trainval", choices=("trainval", "test"))
    parser.add_argument("--photos", type=int, default=80)
    parser.add_argument("--min-shot", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--kinds", default="shape,embedding", help="find.coin_features values to compare")
    parser.add_argument("--l2", default="0.1,0.01", help="find.coin_l2 of each kind, in the order of --kinds")
    parser.add_argument("--encoder", default="efficientnet-lite0")
    args = parser.parse_args()
    kinds, l2s = args.kinds.split(","), [float(v) for v in args.l2.split(",")]
    # the sheet the finders fit on: every item where the estimates fit on all (estimate.train_items)
    sheet = next(p for p in (args.run / "results/for_estimates/items.csv", args.run / "results/items.csv") if p.is_file())
    frames = training_frames(sheet, args.run / "results/frames.csv")
    frames = frames.assign(photo=[str(args.run / p) for p in frames.photo])
    photos = real_photos(args.ecustfd, args.split, args.min_shot, args.photos, args.seed)
    embed = crop_embedder(args.encoder) if any(k != "shape" for k in kinds) else None
    print(f"{len(frames)} training photos of {args.run}; {len(photos)} ECUSTFD {args.split} photos with a coin\n")
    print("| features | l2 | on its own photos | top-1 right | found | wrong | seconds to fit |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
    for kind, l2 in zip(kinds, l2s):
        start = time.perf_counter()
        fitted = fit_coins_on_frames(frames, embed, l2, 0.0, log=lambda _: None, features=kind)
        seconds = time.perf_counter() - start
        detector = CoinDetector.from_dict(fitted)
        real = measure(detector, embed, photos)
        print(f"| {kind} | {l2:g} | {fitted['train_found_share']:.0%} | {real['top-1 right']:.0%} | "
              f"{real['found']:.0%} | {real['wrong']:.0%} | {seconds:.0f} |")


if __name__ == "__main__":
    main()
