"""Plates found, and plates reported where there is none: the geometric finder against the scored one.

    python benchmarks/bench_plates.py --train RUN --test TEST_RUN [--ecustfd ROOT --photos 200 --ecustfd-split test]

RUN is a workflow folder whose dataset was staged (``results/items.csv``, ``results/frames.csv``):
the plate scorer is fitted on its training photos, as rule ``train_plate_finder`` does. TEST_RUN
is a folder staged with other items (another ``dataset.seed``) and photos of which some show no
plate (``dataset.synthfood.photo.plate_probability`` below 1); all its photos are measured. ROOT, ECUSTFD's folder, adds a seeded
sample of its test photos, which all show a plate. For each set:

- plate found: a plate is reported and its ellipse is the true plate (ECUSTFD: a plate is reported);
- false plate: a plate is reported on a photo that shows none;
- seconds per photo, the geometric finder and the scored one measured side by side.
"""

from __future__ import annotations

import argparse
import sys
import time
from pathlib import Path

import numpy as np
import pandas as pd

sys.path.insert(0, str(Path(__file__).resolve().parents[1] / "workflow_scripts"))

from realscale.find.fit import fit_plates_on_frames, training_frames  # noqa: E402
from realscale.find.plates import PlateScorer, label_candidates, score_plate  # noqa: E402
from realscale.io import cell_text, load_image  # noqa: E402
from realscale.segment.plates import plate_in_photo  # noqa: E402


def _frames(run: Path, split: str) -> pd.DataFrame:
    frames = training_frames(str(run / "results/items.csv"), str(run / "results/frames.csv"), split)
    for column in ("photo", "mask", "plate_mask"):
        frames[column] = [str(run / cell_text(p)) if cell_text(p) else "" for p in frames[column]]
    return frames


def _row(name: str, outcomes: list[dict]) -> dict:
    table = pd.DataFrame(outcomes)
    plated, bare = table[table.has_plate], table[~table.has_plate]
    row = {"photos": name, "with a plate": len(plated), "without": len(bare)}
    for finder in ("geometric", "scored"):
        row[f"{finder}: found"] = f"{plated[f'{finder}_found'].mean():.1%}" if len(plated) else "–"
        row[f"{finder}: false"] = f"{bare[f'{finder}_reported'].mean():.1%}" if len(bare) else "–"
        row[f"{finder}: s/photo"] = f"{table[f'{finder}_s'].mean():.3f}"
    return row


def _outcome(photo: str, plate: np.ndarray | None, food: np.ndarray | None, scorer: PlateScorer) -> dict:
    started = time.perf_counter()
    geometric = plate_in_photo(photo)
    geometric_s = time.perf_counter() - started
    started = time.perf_counter()
    scored = score_plate(photo, scorer)
    scored_s = time.perf_counter() - started
    has_plate = plate is None or bool(plate.any())  # None: the photo shows a plate of unknown outline

    def right(ellipse):
        return ellipse is not None and (plate is None or bool(label_candidates([ellipse], plate, food)[0][0]))

    scored_ellipse = scored.ellipse if scored is not None and scored.reported else None
    return {
        "has_plate": has_plate,
        "geometric_reported": geometric is not None,
        "geometric_found": right(None if geometric is None else geometric[0]),
        "geometric_s": geometric_s,
        "scored_reported": scored_ellipse is not None,
        "scored_found": right(scored_ellipse),
        "scored_s": scored_s,
    }


def _ecustfd_photos(root: Path, count: int, seed: int, split: str = "test") -> list[str]:
    test = (root / f"ImageSets/Main/{split}.txt").read_text().split()
    names = [n for n in test if "mix" not in n]
    picked = np.random.default_rng(seed).choice(len(names), size=min(count, len(names)), replace=False)
    return [str(root / "JPEGImages" / f"{names[i]}.JPG") for i in sorted(picked)]


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--train", type=Path, required=True)
    parser.add_argument("--test", type=Path, required=True)
    parser.add_argument("--ecustfd", type=Path)
    parser.add_argument("--photos", type=int, default=200)
    parser.add_argument("--ecustfd-split", default="test", help="trainval: the photos that choices are made on")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args()
    fitted = fit_plates_on_frames(_frames(args.train, "train"), l2=0.01, log=lambda m: print(m, flush=True))
    scorer = PlateScorer.from_dict(fitted)
    rows = []
    test = pd.concat([_frames(args.test, split) for split in ("train", "test")])  # other items than RUN's
    outcomes = [
        _outcome(row.photo, load_image(row.plate_mask, mode="L") > 127, load_image(row.mask, mode="L") > 127, scorer)
        for row in test.itertuples(index=False)
    ]
    rows.append(_row(f"synthfood test ({args.test.name})", outcomes))
    if args.ecustfd:
        photos = _ecustfd_photos(args.ecustfd, args.photos, args.seed, args.ecustfd_split)
        rows.append(_row(f"ECUSTFD {args.ecustfd_split}", [_outcome(p, None, None, scorer) for p in photos]))
    print(f"\nscorer threshold {scorer.threshold:.3f}; on its training photos {scorer.info}\n")
    print(pd.DataFrame(rows).set_index("photos").T.to_markdown())


if __name__ == "__main__":
    main()
