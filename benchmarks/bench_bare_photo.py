"""Estimates of unseen ECUSTFD test photos with nothing but the photo, beside the same photos
with the dataset's food box, coin box and category typed in.

    python benchmarks/bench_bare_photo.py --run RUN --ecustfd ROOT [--photos 24] [--configfile config/ecustfd.yaml]

One top-view photo per test item, from shots that no workflow run reads (``--min-shot``, 5 by
default), is copied into RUN/inputs/ twice: ``bare_<stem>.jpg`` alone, and ``given_<stem>.jpg``
with ``.box.txt``, ``.ref.txt`` and ``.txt`` from the dataset's annotation. Then ``snakemake -j2
estimates/all.csv`` runs in RUN (with ``--configfile`` where given), and the APE of each answer
against the workbook's volume is tabulated, with the mass's against the workbook's weighing (an
estimate's mass uses its category's density from ``config/foods.csv``), how often the coin and
the category were found and right, and how often the food was found (the box of the food
finder, ``estimate.segment: learned``, with IoU >= 0.7 against the annotated one). Photos already estimated are not redone.
"""

from __future__ import annotations

import argparse
import json
import re
import shutil
import subprocess
import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "workflow_scripts"))

from bench_find import annotated_boxes  # noqa: E402
from realscale.adapters.ecustfd import CATEGORY_NAMES, STEM, read_workbook  # noqa: E402
from realscale.find.coins import box_iou  # noqa: E402
from realscale.segment import box_text  # noqa: E402


def unseen_top_photos(root: Path, min_shot: int) -> dict[str, str]:
    """``{item: stem}``: each test item's first top-view photo of shot ``min_shot`` or later."""
    picked: dict[str, str] = {}
    for stem in sorted((root / "ImageSets" / "Main" / "test.txt").read_text().split()):
        match = STEM.match(stem)
        if not match or match["food"].startswith("mix") or match["view"].lower() != "t":
            continue
        item = f"{match['food']}{match['number']}"
        if int(match["shot"]) >= min_shot and item not in picked and (root / "Annotations" / f"{stem}.xml").is_file():
            picked[item] = stem
    return picked


def stage(run: Path, root: Path, item: str, stem: str) -> tuple[str, str]:
    inputs = run / "inputs"
    inputs.mkdir(exist_ok=True)
    name = re.sub(r"[^A-Za-z0-9]", "", stem)
    boxes = annotated_boxes(root / "Annotations" / f"{stem}.xml")
    food_name, food_box = next((n, b[0]) for n, b in boxes.items() if n != "coin")
    for kind in ("bare", "given"):
        shutil.copy(root / "JPEGImages" / f"{stem}.JPG", inputs / f"{kind}_{name}.jpg")
    (inputs / f"given_{name}.box.txt").write_text(box_text(food_box) + "\n")
    (inputs / f"given_{name}.txt").write_text(CATEGORY_NAMES.get(food_name, food_name) + "\n")
    if "coin" in boxes:
        (inputs / f"given_{name}.ref.txt").write_text(f"coin_cny_1yuan {box_text(boxes['coin'][0])}\n")
    return f"bare_{name}", f"given_{name}"


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--run", type=Path, required=True)
    parser.add_argument("--ecustfd", type=Path, required=True)
    parser.add_argument("--photos", type=int, default=24)
    parser.add_argument("--min-shot", type=int, default=5)
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--configfile", default=None)
    parser.add_argument(
        "--snakemake-args", default="", help="more arguments for snakemake, e.g. '--rerun-triggers mtime' in a run folder whose code was updated"
    )
    args = parser.parse_args()
    workbook, _ = read_workbook(args.ecustfd / "density.xls")
    unseen = unseen_top_photos(args.ecustfd, args.min_shot)
    rng = np.random.default_rng(args.seed)
    items = sorted(rng.choice(sorted(unseen), size=min(args.photos, len(unseen)), replace=False))
    names = {item: stage(args.run, args.ecustfd, item, unseen[item]) for item in items}
    command = ["snakemake", "-j2", "estimates/all.csv"] + (["--configfile", args.configfile] if args.configfile else [])
    command += args.snakemake_args.split()
    subprocess.run(command, cwd=args.run, check=True)
    rows = {"bare": [], "given": []}
    for item, (bare, given) in names.items():
        truth, mass = workbook[item].volume_ml, workbook[item].mass_g
        boxes = annotated_boxes(args.ecustfd / "Annotations" / f"{unseen[item]}.xml")
        food_box = next(b[0] for n, b in boxes.items() if n != "coin")
        coin = boxes.get("coin", [None])[0]
        for kind, name in (("bare", bare), ("given", given)):
            answer = json.loads((args.run / "estimates" / f"{name}.json").read_text())
            ref = answer.get("reference_object")
            # boxes are in the prepared photo's pixels: ECUSTFD's 816 px photos are not downscaled
            coin_right = bool(ref) and coin is not None and box_iou(coin, np.array([[float(v) for v in ref["box"].split(",")]]))[0] >= 0.5
            rows[kind].append({
                "item": item,
                "ape": abs(answer["volume_ml"] - truth) / truth * 100,
                "mass_ape": abs(answer["mass_g"] - mass) / mass * 100 if answer.get("mass_g") else float("nan"),
                "food_right": bool((answer.get("food_found") or {}).get("box"))
                and box_iou(food_box, np.array([answer["food_found"]["box"]]))[0] >= 0.7,
                "coin": bool(ref),
                "coin_right": coin_right,
                "category_right": answer["category"] == CATEGORY_NAMES.get(item.rstrip("0123456789"), item.rstrip("0123456789")),
                "confident": answer["confident"],
            })
    print("| what the user gives | photos | MAPE (%) | mass MAPE (%) | food box right | coin used | coin right | category right | confident |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for kind, label in (("given", "food box, coin box and category typed in"), ("bare", "the photo alone")):
        r = rows[kind]
        print(
            f"| {label} | {len(r)} | {np.mean([x['ape'] for x in r]):.1f} | {np.nanmean([x['mass_ape'] for x in r]):.1f} | "
            f"{np.mean([x['food_right'] for x in r]):.0%} | {np.mean([x['coin'] for x in r]):.0%} | "
            f"{np.mean([x['coin_right'] for x in r]):.0%} | {np.mean([x['category_right'] for x in r]):.0%} | "
            f"{np.mean([x['confident'] for x in r]):.0%} |"
        )


if __name__ == "__main__":
    main()
