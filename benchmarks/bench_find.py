"""What a bare photo's finders get right on ECUSTFD's test photos, and what they cost.

    python benchmarks/bench_find.py --run RUN --ecustfd ROOT [--synthfood MAIN_RUN] [--photos 300]

RUN is a workflow folder whose finders were trained (``snakemake -j2
results/models/find/coins.json results/models/find/efficientnet-lite0/silhouette/category.json``,
with ``--configfile config/ecustfd.yaml`` for ECUSTFD-trained ones). ROOT is ECUSTFD's folder.
MAIN_RUN, a finished main job's folder, lends its synthfood photos without a coin, on which
false coins are counted. Measured on a seeded sample of the test photos (``mix`` photos left
out):

- coin found: the best coin reported has IoU >= 0.5 with the annotated coin;
- coin false reports: a coin reported on a synthfood photo without one, and on each test photo
  apart from its coin (no reported box touches the annotated coin);
- food found: the box of the prompt-free mask has IoU >= 0.7 with the annotated food box, for
  GrabCut without a box and, where RUN has one, the food finder (``estimate.segment:
  learned``): its found box, and the box of the GrabCut mask that it prompts; and how often it
  reports a second food on a single-food photo;
- two foods: on the test split's two-food (``mix``) photos, both foods found by the food finder;
- category: the probe's top-1 and top-3 against the item's food, over the test photos whose
  features the run's study table holds;
- seconds per photo for the coin finder and for the prompt-free GrabCut, measured side by side.
"""

from __future__ import annotations

import argparse
import json
import sys
import time
import xml.etree.ElementTree as ET
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "workflow_scripts"))

from realscale.adapters.ecustfd import CATEGORY_NAMES  # noqa: E402
from realscale.find.category import CategoryProbe  # noqa: E402
from realscale.find.coins import CoinDetector, box_iou, find_coins  # noqa: E402
from realscale.find.embed import FeatureMaps, crop_embedder  # noqa: E402
from realscale.find.food import box_category_guess, mask_box  # noqa: E402
from realscale.find.food_box import FoodBoxFinder, find_food_boxes  # noqa: E402
from realscale.errors import InputError  # noqa: E402
from realscale.io import load_image  # noqa: E402
from realscale.segment.segmenters import segment  # noqa: E402
from realscale.study import read_study_table  # noqa: E402


def annotated_boxes(xml: Path) -> dict[str, list[list[float]]]:
    boxes: dict[str, list[list[float]]] = {}
    for obj in ET.parse(xml).getroot().iter("object"):
        box = obj.find("bndbox")
        boxes.setdefault(obj.findtext("name").strip(), []).append(
            [float(box.findtext(k)) for k in ("xmin", "ymin", "xmax", "ymax")]
        )
    return boxes


def test_stems(root: Path) -> list[str]:
    lines = (root / "ImageSets" / "Main" / "test.txt").read_text().split()
    return [s for s in lines if not s.startswith("mix") and (root / "Annotations" / f"{s}.xml").is_file()]


def coins_and_food(root: Path, stems: list[str], detector: CoinDetector, embed, learned=None) -> dict:
    found, apart, food, found_box, learned_food, coin_s, grabcut_s, finder_s, second = [], [], [], [], [], [], [], [], []
    box_top1, box_top3 = [], []
    for n, stem in enumerate(stems, start=1):
        boxes = annotated_boxes(root / "Annotations" / f"{stem}.xml")
        path = root / "JPEGImages" / f"{stem}.JPG"
        photo = load_image(path)
        start = time.perf_counter()
        coins = find_coins(photo, detector, embed)
        coin_s.append(time.perf_counter() - start)
        coin = boxes.get("coin", [None])[0]
        if coin is not None:
            ious = box_iou(coin, np.array([c.box for c in coins])) if coins else np.zeros(0)
            found.append(bool(len(ious)) and ious[0] >= 0.5)
            apart.append(bool((ious == 0).any()) if len(ious) else False)
        foods = [b for name, bs in boxes.items() if name != "coin" for b in bs]
        food_name = next((CATEGORY_NAMES.get(name, name) for name in boxes if name != "coin"), "")
        start = time.perf_counter()
        mask = segment("grabcut", path)
        grabcut_s.append(time.perf_counter() - start)
        if foods:
            food.append(box_iou(mask_box(mask), np.array(foods[:1]))[0] >= 0.7)
            if learned is not None:
                finder, maps, probe = learned
                start = time.perf_counter()
                features = maps(photo)
                boxes = find_food_boxes(features, finder, photo.shape[:2])
                finder_s.append(time.perf_counter() - start)
                box = boxes[0] if boxes else None
                if probe is not None and box is not None:  # the category of the found box
                    top = [g["category"] for g in box_category_guess(probe, features, box.box, photo.shape[:2])["top"]]
                    box_top1.append(top[0] == food_name)
                    box_top3.append(food_name in top)
                second.append(len(boxes) > 1)
                found_box.append(box is not None and box_iou(box.box, np.array(foods[:1]))[0] >= 0.7)
                try:
                    own = segment("grabcut", path, box=tuple(round(v) for v in box.box)) if box else np.zeros(1, bool)
                except InputError:  # GrabCut found nothing in the box
                    own = np.zeros(1, bool)
                learned_food.append(bool(own.any()) and box_iou(mask_box(own), np.array(foods[:1]))[0] >= 0.7)
        if n % 50 == 0:
            print(f"  {n}/{len(stems)} photos", file=sys.stderr)
    return {
        "test photos": len(stems),
        "coin found (IoU >= 0.5)": float(np.mean(found)),
        "coin reported apart from the coin": float(np.mean(apart)),
        "food found (GrabCut, no box; IoU >= 0.7)": float(np.mean(food)),
        **(
            {
                "food found (food finder's box; IoU >= 0.7)": float(np.mean(found_box)),
                "food found (food finder's box, then GrabCut; IoU >= 0.7)": float(np.mean(learned_food)),
                "single-food photos with a second food reported": float(np.mean(second)),
                "s per photo, food finder's box": float(np.mean(finder_s)),
                **(
                    {"category top-1, the found box's probe": float(np.mean(box_top1)), "category top-3, the found box's probe": float(np.mean(box_top3))}
                    if box_top1
                    else {}
                ),
            }
            if learned_food
            else {}
        ),
        "s per photo, coin finder": float(np.mean(coin_s)),
        "s per photo, prompt-free GrabCut (baseline)": float(np.mean(grabcut_s)),
    }


def two_foods(root: Path, learned) -> dict:
    """On the test split's two-food (``mix``) photos: both annotated foods found by the first two
    boxes (IoU >= 0.7 with one each)."""
    finder, maps, _ = learned
    stems = [s for s in (root / "ImageSets" / "Main" / "test.txt").read_text().split() if s.startswith("mix")]
    both, two = [], []
    for stem in stems:
        if not (root / "Annotations" / f"{stem}.xml").is_file():
            continue
        foods = [b for name, bs in annotated_boxes(root / "Annotations" / f"{stem}.xml").items() if name != "coin" for b in bs]
        photo = load_image(root / "JPEGImages" / f"{stem}.JPG")
        boxes = [b.box for b in find_food_boxes(maps(photo), finder, photo.shape[:2])[:2]]
        two.append(len(boxes) == 2)
        both.append(len(boxes) == 2 and all(box_iou(f, np.array(boxes)).max() >= 0.7 for f in foods))
    return {"two-food photos": len(both), "two foods reported": float(np.mean(two)), "both foods found (IoU >= 0.7)": float(np.mean(both))}


def synthfood_false_coins(main_run: Path, detector: CoinDetector, embed) -> dict:
    frames = pd.read_csv(main_run / "results" / "frames.csv", dtype=str).fillna("")
    coinless = frames[frames.ref_object == ""]
    reported = [bool(find_coins(load_image(main_run / p), detector, embed)) for p in coinless.photo]
    return {"synthfood photos without a coin": len(reported), "coin reported on them": float(np.mean(reported))}


def categories(run: Path) -> dict:
    probe_path = next((run / "results" / "models" / "find").glob("*/*/category.json"))
    fitted = json.loads(probe_path.read_text())
    if fitted["model"] is None:
        return {"category probe": f"not fitted: {fitted['reason']}"}
    probe = CategoryProbe.from_dict(fitted)
    if probe.features != "encoder":  # bench_bare_photo.py measures a look probe, on the photos' own masks
        return {"category probe": f"reads the {probe.features}, not the study table's features"}
    study = next((run / "results" / "studies").glob("*/*.npz"))
    table = read_study_table(study)
    items = pd.read_csv(run / "results" / "items.csv", dtype=str).set_index("item_id")
    test = np.array([items.split.get(i) == "test" for i in table.photo_item.astype(str)])
    truth = items.category.reindex(table.photo_item.astype(str)[test]).to_numpy()
    guesses = [probe.guess(f) for f in table.photo_feats[test]]
    top1 = [g["top"][0]["category"] == t for g, t in zip(guesses, truth)]
    top3 = [t in [x["category"] for x in g["top"]] for g, t in zip(guesses, truth)]
    return {
        "category test photos": int(test.sum()),
        "category top-1": float(np.mean(top1)),
        "category top-3": float(np.mean(top3)),
        "category answered unknown": float(np.mean([g["category"] == "" for g in guesses])),
        "category right when answered": float(np.mean([g["category"] == t for g, t in zip(guesses, truth) if g["category"]])),
    }


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", type=Path, required=True)
    parser.add_argument("--ecustfd", type=Path, required=True)
    parser.add_argument("--synthfood", type=Path, default=None)
    parser.add_argument("--photos", type=int, default=300)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--out", type=Path, default=None, help="CSV of the figures")
    args = parser.parse_args()
    fitted = json.loads((args.run / "results" / "models" / "find" / "coins.json").read_text())
    detector = CoinDetector.from_dict(fitted)
    embed = crop_embedder(fitted["encoder"])
    stems = test_stems(args.ecustfd)
    rng = np.random.default_rng(args.seed)
    sample = sorted(rng.choice(stems, size=min(args.photos, len(stems)), replace=False))
    figures = {"coin detector trained on": f"{fitted['photos']} photos ({fitted['photos_with_coin']} with a coin)"}
    food_model = args.run / "results" / "models" / "find" / "food.json"
    learned = None
    if food_model.is_file():
        fitted_food = json.loads(food_model.read_text())
        category = fitted_food.get("category") or {}
        probe = CategoryProbe.from_dict(category) if category.get("model") else None
        learned = (FoodBoxFinder.from_dict(fitted_food), FeatureMaps(fitted_food["encoder"]), probe)
    figures.update(coins_and_food(args.ecustfd, list(sample), detector, embed, learned))
    if learned is not None:
        figures.update(two_foods(args.ecustfd, learned))
    if args.synthfood:
        figures.update(synthfood_false_coins(args.synthfood, detector, embed))
    figures.update(categories(args.run))
    print("| figure | value |\n| --- | ---: |")
    for key, value in figures.items():
        print(f"| {key} | {value:.3f} |" if isinstance(value, float) else f"| {key} | {value} |")
    if args.out:
        pd.DataFrame({"figure": list(figures), "value": list(figures.values())}).to_csv(args.out, index=False)


if __name__ == "__main__":
    main()
