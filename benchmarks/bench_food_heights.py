"""How tall each food stands in side photos: the food box's height over its width, on ECUSTFD's
side photos of the split's items against a run's synthfood photos taken from low down.

    python benchmarks/bench_food_heights.py --ecustfd ROOT --run RUN [--split trainval] [--max-elevation 25]

ECUSTFD's side photos are shot about level with the plate; a run's synthfood photos at
``--max-elevation`` degrees or lower are its nearest. Both boxes include a little of the food's
top seen in perspective, so for a round food (apple, orange, peach, tomato, plum) a shape whose
synthfood ratio matches ECUSTFD's stands as tall as the real food does. For a long or flat food
the ratio depends on how it is turned to the camera and on the elevation (a flat food's top
fills much of its box), so it says little there. The medians per food are printed, with how many
photos each rests on.
"""

from __future__ import annotations

import argparse
import json
import sys
from collections import defaultdict
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "workflow_scripts"))
sys.path.insert(0, str(Path(__file__).resolve().parent))

from bench_bare_photo import STEM  # noqa: E402
from bench_find import annotated_boxes  # noqa: E402
from realscale.io import load_image  # noqa: E402

#: ECUSTFD's folder names of two foods, as config/foods.csv names them.
ECUSTFD_NAMES = {"qiwi": "kiwi", "fired_dough_twist": "fried_dough_twist"}


def box_ratio(box) -> float:
    x0, y0, x1, y1 = box
    return (y1 - y0) / (x1 - x0)


def ecustfd_ratios(root: Path, split: str) -> dict[str, list[float]]:
    """Each food's side photos' food-box height over width, for the split's items."""
    out: dict[str, list[float]] = defaultdict(list)
    for stem in (root / "ImageSets" / "Main" / f"{split}.txt").read_text().split():
        match = STEM.match(stem)
        xml = root / "Annotations" / f"{stem}.xml"
        if not match or match["food"].startswith("mix") or match["view"].lower() != "s" or not xml.is_file():
            continue
        food = [boxes[0] for name, boxes in annotated_boxes(xml).items() if name != "coin"]
        if food and food[0][2] > food[0][0]:
            out[ECUSTFD_NAMES.get(match["food"], match["food"])].append(box_ratio(food[0]))
    return out


def synthfood_ratios(run: Path, max_elevation: float) -> dict[str, list[float]]:
    """Each category's low photos' mask-box height over width, for every synthfood item of ``run``."""
    out: dict[str, list[float]] = defaultdict(list)
    for meta_path in sorted((run / "data" / "synthfood").glob("*/meta.json")):
        meta = json.loads(meta_path.read_text())
        for frame in meta["frames"]:
            if float(frame["elevation_deg"]) > max_elevation:
                continue
            ys, xs = np.nonzero(load_image(run / frame["mask"], mode="L") > 127)
            if len(xs):
                out[meta["category"]].append((ys.ptp() + 1) / (xs.ptp() + 1))
    return out


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--ecustfd", type=Path, required=True, help="ECUSTFD's root (JPEGImages, Annotations, ImageSets)")
    parser.add_argument("--run", type=Path, required=True, help="a workflow folder with data/synthfood")
    parser.add_argument("--split", default="trainval", help="ECUSTFD's items to read (default trainval)")
    parser.add_argument("--max-elevation", type=float, default=25.0, help="synthfood photos at or below it (degrees)")
    args = parser.parse_args()
    real, synth = ecustfd_ratios(args.ecustfd, args.split), synthfood_ratios(args.run, args.max_elevation)
    if not synth:
        raise SystemExit(f"no synthfood photo at or below {args.max_elevation} degrees in {args.run / 'data' / 'synthfood'}")
    print(f"| food | ECUSTFD {args.split} side photos | photos | synthfood low photos | photos |")
    print("| --- | ---: | ---: | ---: | ---: |")
    for food in sorted(set(real) & set(synth)):
        print(f"| {food} | {np.median(real[food]):.2f} | {len(real[food])} | {np.median(synth[food]):.2f} | {len(synth[food])} |")


if __name__ == "__main__":
    main()
