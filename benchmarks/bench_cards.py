"""What the bank-card finder gets right on synthfood photos with cards, and its false cards on
photos that show none (synthfood's and ECUSTFD's), with its cost.

    python benchmarks/bench_cards.py --run RUN --ecustfd ROOT [--items 3] [--frames 3] [--photos 100]

RUN is made if it is not there: a workflow folder (code linked, config copied) whose synthfood
puts a card in half of the photos (``dataset.synthfood.photo.cards.probability: 0.5``), of 4
categories x ``--items`` items x ``--frames`` photos, half of the items for testing. The
workflow makes its photos and trains the card finder on the training items (``snakemake -j2
results/frames.csv results/models/find/cards.json``). Measured on the test items' photos:

- card found: the best card reported has IoU >= 0.5 with the recorded card's box;
- false cards: a card reported on a test photo without one, and on ``--photos`` of ECUSTFD's
  photos (a seeded sample; they show a coin, never a card);
- seconds per photo of ``find_cards`` (proposals, crops, embedding, scores).
"""

from __future__ import annotations

import argparse
import json
import shutil
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd
import yaml

REPO = Path(__file__).resolve().parents[1]
sys.path.insert(0, str(REPO / "workflow_scripts"))

from realscale.find.cards import find_cards, load_card_detector  # noqa: E402
from realscale.find.coins import box_iou  # noqa: E402
from realscale.find.embed import crop_embedder  # noqa: E402
from realscale.io import cell_text, load_image  # noqa: E402
from realscale.segment.boxes import parse_box  # noqa: E402

CATEGORIES = ["apple", "orange", "banana", "bread_slice"]
CODE = ("Snakefile", "rules", "workflow_scripts", "report", "profiles")


def make_run(run: Path, items: int, frames: int) -> None:
    """A workflow folder at ``run`` with the card-bearing synthfood config (kept where it is)."""
    run.mkdir(parents=True, exist_ok=True)
    for name in CODE:
        if not (run / name).exists():
            (run / name).symlink_to(REPO / name)
    shutil.copytree(REPO / "config", run / "config", dirs_exist_ok=True)
    config = yaml.safe_load((REPO / "config" / "config.yaml").read_text())
    dataset = config["dataset"]
    dataset.update(test_fraction=0.5, frames_per_item=frames)
    dataset["synthfood"].update(categories=CATEGORIES, items_per_category=items)
    dataset["synthfood"]["photo"]["cards"] = {"probability": 0.5, "objects": ["card_id1"]}
    (run / "config" / "config.yaml").write_text(yaml.safe_dump(config, sort_keys=False))


def build(run: Path) -> None:
    snakemake = Path(sys.executable).with_name("snakemake")
    targets = ["results/frames.csv", "results/models/find/cards.json"]
    subprocess.run([str(snakemake), "-j2", *targets, "--quiet", "rules"], cwd=run, check=True)


def test_photos(run: Path) -> pd.DataFrame:
    items = pd.read_csv(run / "results/items.csv", dtype={"item_id": str, "split": str})
    frames = pd.read_csv(run / "results/frames.csv", dtype={"item_id": str, "ref_object": str, "ref_box": str})
    test = frames[frames.item_id.isin(items[items.split == "test"].item_id)]
    return test.assign(photo=[str(run / p) if not Path(p).is_absolute() else p for p in test.photo])


def ecustfd_photos(root: Path, count: int, seed: int = 0, split: str = "trainval") -> list[Path]:
    """A seeded sample of ECUSTFD's photos of ``split`` (trainval: the photos that choices are made on)."""
    stems = (root / "ImageSets" / "Main" / f"{split}.txt").read_text().split()
    photos = sorted(root / "JPEGImages" / f"{stem}.JPG" for stem in stems)
    picked = np.random.default_rng(seed).choice(len(photos), size=min(count, len(photos)), replace=False)
    return [photos[i] for i in sorted(picked)]


def measure(run: Path, ecustfd: Path, count: int, seed: int = 1) -> dict:
    detector, reason = load_card_detector(run / "results/models/find/cards.json")
    if detector is None:
        return {"fitted": False, "reason": reason}
    embed = crop_embedder(detector.info["encoder"])
    found, false_synth, false_ecustfd, seconds = [], [], [], []
    for row in test_photos(run).itertuples(index=False):
        started = time.perf_counter()
        cards = find_cards(load_image(row.photo), detector, embed)
        seconds.append(time.perf_counter() - started)
        truth = parse_box(cell_text(row.ref_box)) if cell_text(row.ref_object).startswith("card") else None
        if truth is None:
            false_synth.append(bool(cards))
        else:
            found.append(bool(cards) and box_iou(truth, np.array([cards[0].box]))[0] >= 0.5)
    print(f"{len(seconds)} synthfood test photos measured", file=sys.stderr)
    for n, path in enumerate(ecustfd_photos(ecustfd, count, seed), start=1):
        started = time.perf_counter()
        false_ecustfd.append(bool(find_cards(load_image(path), detector, embed)))
        seconds.append(time.perf_counter() - started)
        if n % 20 == 0:
            print(f"{n} ECUSTFD photos measured, {sum(false_ecustfd)} with a card", file=sys.stderr)
    return {
        "fitted": True,
        "threshold": round(detector.threshold, 4),
        "train": detector.info,
        "card_found_share": _share(found),
        "false_share_synthfood_without_card": _share(false_synth),
        "false_share_ecustfd": _share(false_ecustfd),
        "seconds_per_photo": round(float(np.mean(seconds)), 3),
    }


def _share(flags: list[bool]) -> dict:
    return {"share": round(float(np.mean(flags)), 3) if flags else None, "photos": len(flags), "hits": int(sum(flags))}


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--run", type=Path, required=True)
    parser.add_argument("--ecustfd", type=Path, required=True)
    parser.add_argument("--items", type=int, default=3, help="items per category (4 categories)")
    parser.add_argument("--frames", type=int, default=3, help="photos per item")
    parser.add_argument("--photos", type=int, default=100, help="ECUSTFD photos, as negatives")
    parser.add_argument("--seed", type=int, default=1, help="of the ECUSTFD sample (0 drew the photos the settings were chosen on)")
    args = parser.parse_args()
    if not (args.run / "config").is_dir():
        make_run(args.run, args.items, args.frames)
    build(args.run)
    print(json.dumps(measure(args.run, args.ecustfd, args.photos, args.seed), indent=2))


if __name__ == "__main__":
    main()
