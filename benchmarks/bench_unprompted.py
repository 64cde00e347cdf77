"""GrabCut without a food box against GrabCut from the annotated box, on ECUSTFD photos that no
workflow run reads, with and without the settings under study.

    python benchmarks/bench_unprompted.py --ecustfd ROOT [--split trainval] [--view t] [--nth 0] \
        [--baseline shadow_chroma=0] [--variant shadow_chroma=24 [--variant shadow_chroma=20 ...]] \
        [--plates RUN/results/models/find/plates.json]

Each ``split`` item's ``nth`` photo of ``view`` (t: top, s: side) of shot ``--min-shot`` or later
is segmented three ways: from its annotated food box (the ECUSTFD paper's prompt, taken as the
reference mask), and without a box under the ``--baseline`` settings and each ``--variant``'s
(``SegmentConfig`` fields; by default the food's shadow test off and on). For each unprompted
way: the IoU with the reference mask (median, mean, share at least 0.8), the median
|ln(area / reference area)|, and the MAPE of area^1.5 (the error a volume from the mask's area
would carry), with the seconds per photo. ``--plates``, a run's fitted plate scorer, adds the
baseline's settings with the plate that the scorer chooses (what an estimate's GrabCut uses)
in place of the widest candidate.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "workflow_scripts"))

from bench_bare_photo import unseen_top_photos  # noqa: E402
from bench_find import annotated_boxes  # noqa: E402
from realscale.find.plates import load_plate_scorer  # noqa: E402
from realscale.segment.segmenters import segment  # noqa: E402


def _params(pairs: list[str]) -> dict[str, float]:
    return {key: float(value) for key, value in (pair.split("=", 1) for pair in pairs)}


def _row(name: str, ious: list[float], ratios: list[float], seconds: float) -> str:
    ious, ratios = np.array(ious), np.array(ratios)
    ape = 100 * np.mean(np.abs(np.exp(1.5 * ratios) - 1))
    return (
        f"| {name} | {len(ious)} | {np.median(ious):.3f} | {ious.mean():.3f} | {100 * np.mean(ious >= 0.8):.0f}% "
        f"| {np.median(np.abs(ratios)):.3f} | {ape:.1f}% | {seconds / max(len(ious), 1):.2f} |"
    )


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--ecustfd", type=Path, required=True)
    parser.add_argument("--split", default="trainval")
    parser.add_argument("--view", default="t", choices=("t", "s"))
    parser.add_argument("--min-shot", type=int, default=5)
    parser.add_argument("--nth", type=int, default=0, help="which later photo of each item (0: the first)")
    parser.add_argument("--photos", type=int, default=0, help="at most this many (0: all)")
    parser.add_argument("--baseline", nargs="*", default=["shadow_chroma=0"])
    parser.add_argument("--variant", nargs="+", action="append", help="a set of settings to measure (repeatable; default shadow_chroma=24)")
    parser.add_argument("--plates", type=Path, default=None, help="a run's plate scorer: also the baseline on its chosen plate")
    args = parser.parse_args()

    stems = list(unseen_top_photos(args.ecustfd, args.min_shot, args.view, args.split, args.nth).values())
    stems = stems[: args.photos] if args.photos else stems
    ways = {" ".join(args.baseline) or "defaults": _params(args.baseline)}
    ways |= {" ".join(variant): _params(variant) for variant in args.variant or [["shadow_chroma=24"]]}
    if args.plates is not None:
        scorer = load_plate_scorer(str(args.plates))
        if scorer is None:
            parser.error(f"{args.plates} holds no fitted plate scorer")
        ways[f"{' '.join(args.baseline) or 'defaults'}, the scorer's plate"] = _params(args.baseline) | {"choose_plate": scorer.choose}
    ious = {name: [] for name in ways}
    ratios = {name: [] for name in ways}
    seconds = dict.fromkeys(ways, 0.0)
    for n, stem in enumerate(stems, start=1):
        path = args.ecustfd / "JPEGImages" / f"{stem}.JPG"
        food_box = next(b[0] for name, b in annotated_boxes(args.ecustfd / "Annotations" / f"{stem}.xml").items() if name != "coin")
        reference = segment("grabcut", path, box=tuple(food_box))
        line = [stem]
        for name, params in ways.items():
            start = time.perf_counter()
            mask = segment("grabcut", path, params=params)
            seconds[name] += time.perf_counter() - start
            iou = (mask & reference).sum() / max((mask | reference).sum(), 1)
            ious[name].append(float(iou))
            ratios[name].append(float(np.log(max(mask.sum(), 1) / max(reference.sum(), 1))))
            line.append(f"{iou:.3f}")
        print(f"[{n}/{len(stems)}] " + " ".join(line), file=sys.stderr, flush=True)

    print(f"ECUSTFD {args.split}, view {args.view}, photo {args.nth} of shot {args.min_shot} or later, against the box-prompted mask:\n")
    print("| unprompted GrabCut | photos | IoU median | IoU mean | IoU >= 0.8 | median abs ln area ratio | area^1.5 APE | s per photo |")
    print("| --- | ---: | ---: | ---: | ---: | ---: | ---: | ---: |")
    for name in ways:
        print(_row(name, ious[name], ratios[name], seconds[name]))


if __name__ == "__main__":
    main()
