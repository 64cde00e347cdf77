"""Estimates of unseen ECUSTFD test photos with nothing but the photo, beside the same photos
with the dataset's food box, coin box and category typed in.

    python benchmarks/bench_bare_photo.py --run RUN --ecustfd ROOT [--photos 24] [--split trainval] [--nth 0] \
        [--kinds bare,given] [--two-photo] [--configfile config/ecustfd.yaml]

One top-view photo per test item, from shots that no workflow run reads (``--min-shot``, 5 by
default; ``--nth`` picks a later one), is copied into RUN/inputs/ once per kind: ``bare_<stem>.jpg``
alone, ``given_<stem>.jpg`` with ``.box.txt``, ``.ref.txt`` and ``.txt`` from the dataset's
annotation, ``coin_`` or ``category_`` with only that one, ``coincategory_`` with both, and
``nocoin_`` alone with its annotated coin painted out (OpenCV's inpainting), where a coin found
is a false one. Then ``snakemake -j2
estimates/all.csv`` runs in RUN (with ``--configfile`` where given), and the APE of each answer
against the workbook's volume is tabulated, with the mass's against the workbook's weighing (an
estimate's mass uses its category's density from ``config/foods.csv``) and of its kcal against the weighed mass at the true food's kcal per gram, how often the coin and
the category were found and right, and how often the food was found (the box of the food
finder, ``estimate.segment: learned``, with IoU >= 0.7 against the annotated one), and how often the
volume's, the mass's and the kcal's 80% intervals hold the truth. Photos already estimated are not redone.
"""

from __future__ import annotations

import argparse
import json
import re
import subprocess
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "workflow_scripts"))

from bench_find import annotated_boxes  # noqa: E402
from realscale.adapters.ecustfd import CATEGORY_NAMES, STEM, read_workbook  # noqa: E402
from realscale.find.coins import box_iou  # noqa: E402
from realscale.foods import load_foods  # noqa: E402
from realscale.methods import TWO_PHOTO_METHODS  # noqa: E402
from realscale.segment.boxes import box_text  # noqa: E402


def unseen_top_photos(root: Path, min_shot: int, view: str = "t", split: str = "test", nth: int = 0) -> dict[str, str]:
    """``{item: stem}``: each ``split`` item's first (or ``nth``, from 0) annotated photo of
    ``view`` (t: top, s: side) of shot ``min_shot`` or later."""
    picked: dict[str, str] = {}
    seen: dict[str, int] = {}
    for stem in sorted((root / "ImageSets" / "Main" / f"{split}.txt").read_text().split()):
        match = STEM.match(stem)
        if not match or match["food"].startswith("mix") or match["view"].lower() != view:
            continue
        item = f"{match['food']}{match['number']}"
        if int(match["shot"]) >= min_shot and (root / "Annotations" / f"{stem}.xml").is_file():
            if seen.get(item, 0) == nth:
                picked[item] = stem
            seen[item] = seen.get(item, 0) + 1
    return picked


def _put(path: Path, data: bytes | str) -> None:
    """Write ``data`` to ``path`` unless it holds it already: a staged photo keeps its mtime, so a
    second run of the benchmark (another ``--configfile``) redoes only what its settings change."""
    data = data.encode() if isinstance(data, str) else data
    if not path.is_file() or path.read_bytes() != data:
        path.write_bytes(data)


#: What each kind of copy has typed in beside the photo: the food box, the category, the coin box.
TYPED_IN = {
    "bare": (), "given": ("box", "category", "coin"), "coin": ("coin",), "category": ("category",),
    "coincategory": ("coin", "category"), "nocoin": (),
}


def without_coin(photo: Path, coins: list) -> bytes:
    """The JPEG of ``photo`` with each annotated coin (x0, y0, x1, y1) painted out: an ellipse a
    third wider than its box, filled from its surroundings (Telea's inpainting)."""
    import cv2

    image = cv2.imread(str(photo))
    if image is None:
        raise SystemExit(f"cannot read photo {photo}")
    mask = np.zeros(image.shape[:2], np.uint8)
    for x0, y0, x1, y1 in coins:
        centre, axes = (int((x0 + x1) / 2), int((y0 + y1) / 2)), (int(0.65 * (x1 - x0)), int(0.65 * (y1 - y0)))
        cv2.ellipse(mask, centre, axes, 0, 0, 360, 255, -1)
    ok, data = cv2.imencode(".jpg", cv2.inpaint(image, mask, 7, cv2.INPAINT_TELEA), [cv2.IMWRITE_JPEG_QUALITY, 92])
    if not ok:
        raise SystemExit(f"cannot encode {photo} with its coin painted out")
    return data.tobytes()


def stage(run: Path, root: Path, item: str, stem: str, kinds=("bare", "given"), name: str = "", suffix: str = "") -> tuple[str, ...]:
    """Copies of the photo ``stem`` in RUN/inputs/ as ``<kind>_<name><suffix>.jpg``, each with
    what :data:`TYPED_IN` gives its kind from the annotation beside it (``two<kind>``: the same,
    for a two-photo pair)."""
    inputs = run / "inputs"
    inputs.mkdir(exist_ok=True)
    name = name or re.sub(r"[^A-Za-z0-9]", "", stem)
    boxes = annotated_boxes(root / "Annotations" / f"{stem}.xml")
    food_name, food_box = next((n, b[0]) for n, b in boxes.items() if n != "coin")
    for kind in kinds:
        photo = f"{kind}_{name}{suffix}"
        source = root / "JPEGImages" / f"{stem}.JPG"
        _put(inputs / f"{photo}.jpg", without_coin(source, boxes.get("coin", [])) if kind == "nocoin" else source.read_bytes())
        typed = TYPED_IN[kind.removeprefix("two") or "bare"]
        if "box" in typed:
            _put(inputs / f"{photo}.box.txt", box_text(food_box) + "\n")
        if "category" in typed:
            _put(inputs / f"{photo}.txt", CATEGORY_NAMES.get(food_name, food_name) + "\n")
        if "coin" in typed and "coin" in boxes:
            _put(inputs / f"{photo}.ref.txt", f"coin_cny_1yuan {box_text(boxes['coin'][0])}\n")
    return tuple(f"{kind}_{name}" for kind in kinds)


def mix_top_photos(root: Path, count: int, seed: int) -> dict[str, str]:
    """``{mix item: stem}``: the first top view of ``count`` seeded test mix items."""
    picked: dict[str, str] = {}
    for stem in sorted((root / "ImageSets" / "Main" / "test.txt").read_text().split()):
        match = STEM.match(stem)
        if match and match["food"].startswith("mix") and match["view"].lower() == "t":
            item = f"{match['food']}{match['number']}"
            if item not in picked and (root / "Annotations" / f"{stem}.xml").is_file():
                picked[item] = stem
    rng = np.random.default_rng(seed)
    return {item: picked[item] for item in sorted(rng.choice(sorted(picked), size=min(count, len(picked)), replace=False))}


def stage_mix(run: Path, root: Path, stem: str) -> tuple[str, str, dict]:
    """The bare and typed-in copies of a mix photo, and its annotated food boxes ``{food: box}``."""
    inputs = run / "inputs"
    inputs.mkdir(exist_ok=True)
    name = re.sub(r"[^A-Za-z0-9]", "", stem)
    boxes = {n: b[0] for n, b in annotated_boxes(root / "Annotations" / f"{stem}.xml").items() if n != "coin"}
    for kind in ("mix", "mixgiven"):
        _put(inputs / f"{kind}_{name}.jpg", (root / "JPEGImages" / f"{stem}.JPG").read_bytes())
    _put(inputs / f"mixgiven_{name}.box.txt", "".join(box_text(b) + "\n" for b in boxes.values()))
    _put(inputs / f"mixgiven_{name}.txt", "".join(CATEGORY_NAMES.get(n, n) + "\n" for n in boxes))
    return f"mix_{name}", f"mixgiven_{name}", boxes


def photo_answers(run: Path, name: str) -> list[dict]:
    """The answers of each food of a photo, its first food's first."""
    first = json.loads((run / "estimates" / f"{name}.json").read_text())
    return [first] + [json.loads((run / "estimates" / f"{f['name']}.json").read_text()) for f in first.get("foods", [])[1:]]


def _kcal_ape(answer: dict, mass_g: float, truth_food) -> float:
    """The answer's kcal against the weighed mass's kcal at the true food's energy density
    (``config/foods.csv``); NaN where either is unknown."""
    if truth_food is None or answer.get("kcal") is None:
        return float("nan")
    truth = mass_g * truth_food.kcal_per_g
    return abs(answer["kcal"] - truth) / truth * 100


def _inside(answer: dict, truth: float | None, key: str = "interval_ml") -> float:
    """1 where the truth lies in the answer's interval ``key`` (the volume's, ``mass_g_interval``
    or ``kcal_interval``), 0 where not, NaN without one or without a truth."""
    interval = answer.get(key)
    return float(interval[0] <= truth <= interval[1]) if interval and truth is not None else float("nan")


def mix_food_rows(answers: list[dict], boxes: dict, truths: dict) -> list[dict]:
    """Per annotated food: the APE of the estimated food that overlaps its box most (None: missed)."""
    rows = []
    for food, box in boxes.items():
        truth = truths.get(food)
        if truth is None:
            continue
        overlaps = [box_iou(box, np.array([a["food_found"]["box"]]))[0] if (a.get("food_found") or {}).get("box") else 0.0 for a in answers]
        best = int(np.argmax(overlaps))
        found = overlaps[best] >= 0.5
        answer = answers[best]
        rows.append({
            "food": food,
            "found": found,
            "ape": abs(answer["volume_ml"] - truth.volume_ml) / truth.volume_ml * 100 if found else float("nan"),
            "mass_ape": abs(answer["mass_g"] - truth.mass_g) / truth.mass_g * 100 if found and answer.get("mass_g") else float("nan"),
            "category_right": found and answer["category"] == CATEGORY_NAMES.get(food, food),
            "inside": _inside(answer, truth.volume_ml) if found else float("nan"),
        })
    return rows


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", type=Path, required=True)
    parser.add_argument("--ecustfd", type=Path, required=True)
    parser.add_argument("--photos", type=int, default=24)
    parser.add_argument("--min-shot", type=int, default=5)
    parser.add_argument("--nth", type=int, default=0, help="which later photo of each item and view (0: the first; 1: a second set, held out)")
    parser.add_argument(
        "--split", default="test", choices=("test", "trainval"),
        help="whose photos: trainval for choosing settings (a synthfood-trained model never saw them), test to report",
    )
    parser.add_argument(
        "--kinds", default="bare,given",
        help="which copies of each photo: bare (the photo alone), given (food box, category and coin typed in), coin or category (only that typed in), coincategory (both), nocoin (the photo alone, its coin painted out)",
    )
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--mix", type=int, default=0, help="two-food (mix) test photos to estimate too")
    parser.add_argument("--two-photo", action="store_true", help="each item's top photo with a side photo too (<name>.side.jpg)")
    parser.add_argument("--configfile", default=None)
    parser.add_argument(
        "--snakemake-args", default="", help="more arguments for snakemake, e.g. '--rerun-triggers mtime' in a run folder whose code was updated"
    )
    args = parser.parse_args()
    workbook, mixed = read_workbook(args.ecustfd / "density.xls")
    foods = load_foods(args.run / "config" / "foods.csv")
    unseen = unseen_top_photos(args.ecustfd, args.min_shot, split=args.split, nth=args.nth)
    rng = np.random.default_rng(args.seed)
    items = sorted(rng.choice(sorted(unseen), size=min(args.photos, len(unseen)), replace=False))
    kinds = tuple(args.kinds.split(","))
    names = {item: stage(args.run, args.ecustfd, item, unseen[item], kinds) for item in items}
    sides = unseen_top_photos(args.ecustfd, args.min_shot, view="s", split=args.split, nth=args.nth) if args.two_photo else {}
    for item in items:
        if item in sides:  # top and side, bare and typed in: two_<top>.jpg + two_<top>.side.jpg
            top = re.sub(r"[^A-Za-z0-9]", "", unseen[item])
            two = tuple("two" + kind.removeprefix("bare") for kind in kinds)
            names[item] += stage(args.run, args.ecustfd, item, unseen[item], two, top)
            stage(args.run, args.ecustfd, item, sides[item], two, top, ".side")
    mixes = {item: stage_mix(args.run, args.ecustfd, stem) for item, stem in mix_top_photos(args.ecustfd, args.mix, args.seed).items()}
    command = ["snakemake", "-j2"] + (["--configfile", args.configfile] if args.configfile else [])
    # each answer named too: with --rerun-triggers mtime, snakemake leaves a deleted one missing
    # while estimates/all.csv is newer than the photos
    answers = [f"estimates/{name}.json" for staged in [*names.values(), *((b, g) for b, g, _ in mixes.values())] for name in staged]
    command += [*args.snakemake_args.split(), "--", "estimates/all.csv", *answers]
    subprocess.run(command, cwd=args.run, check=True)
    rows = defaultdict(list)  # the answers of each kind (bare, given, two, twogiven, ...)
    for item, staged in names.items():
        truth, mass = workbook[item].volume_ml, workbook[item].mass_g
        boxes = annotated_boxes(args.ecustfd / "Annotations" / f"{unseen[item]}.xml")
        food_box = next(b[0] for n, b in boxes.items() if n != "coin")
        coin = boxes.get("coin", [None])[0]
        truth_category = CATEGORY_NAMES.get(item.rstrip("0123456789"), item.rstrip("0123456789"))
        truth_food = foods.get(truth_category)
        for name in staged:
            kind = name.split("_", 1)[0]
            answer = json.loads((args.run / "estimates" / f"{name}.json").read_text())
            ref = answer.get("reference_object")
            # boxes are in the prepared photo's pixels: ECUSTFD's 816 px photos are not downscaled
            coin_right = bool(ref) and coin is not None and box_iou(coin, np.array([[float(v) for v in ref["box"].split(",")]]))[0] >= 0.5
            rows[kind].append({
                "item": item,
                "ape": abs(answer["volume_ml"] - truth) / truth * 100,
                "mass_ape": abs(answer["mass_g"] - mass) / mass * 100 if answer.get("mass_g") else float("nan"),
                "kcal_ape": _kcal_ape(answer, mass, truth_food),
                "food_right": bool((answer.get("food_found") or {}).get("box"))
                and box_iou(food_box, np.array([answer["food_found"]["box"]]))[0] >= 0.7,
                "coin": bool(ref),
                "coin_right": coin_right,
                "category_right": answer["category"] == truth_category,
                "confident": answer["confident"],
                "inside": _inside(answer, truth),
                "mass_inside": _inside(answer, mass, "mass_g_interval"),
                "kcal_inside": _inside(answer, None if truth_food is None else mass * truth_food.kcal_per_g, "kcal_interval"),
                "two_view": answer.get("method") in TWO_PHOTO_METHODS,
            })
    if mixes:
        truths = {(row.item_id, row.food): row for row in mixed}
        mix_rows = {"bare": [], "given": []}
        for item, (bare, given, boxes) in mixes.items():
            foods = {food: truths.get((item, food)) for food in boxes}
            for kind, name in (("bare", bare), ("given", given)):
                mix_rows[kind] += mix_food_rows(photo_answers(args.run, name), boxes, foods)
        print(f"\n**Two foods in one photo**: {len(mixes)} mix test photos, {len(mix_rows['bare'])} foods\n")
        print("| what the user gives | foods | found | per-food MAPE (%) | mass MAPE (%) | category right | inside the 80% interval |")
        print("| --- | ---: | ---: | ---: | ---: | ---: | ---: |")
        for kind, label in (("given", "both boxes and categories typed in"), ("bare", "the photo alone")):
            r = mix_rows[kind]
            print(
                f"| {label} | {len(r)} | {np.mean([x['found'] for x in r]):.0%} | {np.nanmean([x['ape'] for x in r]):.1f} | "
                f"{np.nanmean([x['mass_ape'] for x in r]):.1f} | {np.mean([x['category_right'] for x in r]):.0%} | "
                f"{np.nanmean([x['inside'] for x in r]):.0%} |"
            )
        print()
    print("**One food per photo**\n")
    print(
        "| what the user gives | photos | MAPE (%) | mass MAPE (%) | kcal MAPE (%) | food box right | coin used | coin right | category right "
        "| confident | inside the 80% interval | mass inside | kcal inside | MAPE of the confident |"
    )
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    labels = {
        "given": "food box, coin box and category typed in",
        "bare": "the photo alone",
        "coin": "the coin box typed in",
        "category": "the category typed in",
        "coincategory": "the coin box and the category typed in",
        "nocoin": "the photo alone, its coin painted out (a coin used is a false one)",
        "twogiven": "top and side photo, boxes and category typed in",
        "two": "top and side photo alone",
        "twocoin": "top and side photo, coin boxes typed in",
        "twocategory": "top and side photo, category typed in",
        "twocoincategory": "top and side photo, coin boxes and category typed in",
    }
    for kind, label in labels.items():
        r = rows[kind]
        if not r:
            continue
        if kind.startswith("two"):
            label += f" (both used: {np.mean([x['two_view'] for x in r]):.0%})"
        print(
            f"| {label} | {len(r)} | {np.mean([x['ape'] for x in r]):.1f} | {np.nanmean([x['mass_ape'] for x in r]):.1f} | "
            f"{np.nanmean([x['kcal_ape'] for x in r]):.1f} | {np.mean([x['food_right'] for x in r]):.0%} | {np.mean([x['coin'] for x in r]):.0%} | "
            f"{np.mean([x['coin_right'] for x in r]):.0%} | {np.mean([x['category_right'] for x in r]):.0%} | "
            f"{np.mean([x['confident'] for x in r]):.0%} | {np.nanmean([x['inside'] for x in r]):.0%} | "
            f"{np.nanmean([x['mass_inside'] for x in r]):.0%} | {np.nanmean([x['kcal_inside'] for x in r]):.0%} | "
            f"{np.mean([x['ape'] for x in r if x['confident']] or [np.nan]):.1f} |"
        )


if __name__ == "__main__":
    main()
