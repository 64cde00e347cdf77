"""The foods of a photo: each one's estimate unit and entry, and is its mask plausibly one food?
Checks and a score, so that a bad mask never gives a confident number.

The bounds were read off the box-prompted GrabCut masks of ECUSTFD's staged photos (solidity:
1st percentile 0.75, median 0.99; area: 1.2–33% of the photo) and are set wide of them.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Mapping, Sequence

import cv2
import numpy as np

from ..errors import InputError
from ..user_inputs import unit_parts
from .category import CategoryProbe
from .food_box import FoundBox, box_feature

#: The food's share of the photo's pixels must lie in this range.
AREA_SHARE = (0.004, 0.6)
#: Area over convex-hull area: lower is a ragged or split mask (a gap between fingers, shadows).
MIN_SOLIDITY = 0.7
#: Share of the mask's outline on the photo's edge: higher is a food cut off by the frame.
MAX_EDGE_SHARE = 0.25


@dataclass(frozen=True)
class MaskQuality:
    score: float  # 0..1: the worst of the checks' margins (1 well inside every bound, 0 at or past one)
    area_share: float
    solidity: float
    edge_share: float
    problems: tuple[str, ...]

    def to_dict(self) -> dict:
        return {
            "score": round(self.score, 3),
            "area_share": round(self.area_share, 4),
            "solidity": round(self.solidity, 3),
            "edge_share": round(self.edge_share, 3),
            "problems": list(self.problems),
        }


def mask_box(mask: np.ndarray) -> tuple[float, float, float, float] | None:
    """(x0, y0, x1, y1), end-exclusive pixels, around a bool mask's food; None where it is empty."""
    ys, xs = np.nonzero(mask)
    if not len(xs):
        return None
    return (float(xs.min()), float(ys.min()), float(xs.max() + 1), float(ys.max() + 1))


def mask_quality(mask: np.ndarray) -> MaskQuality:
    """Check a bool food mask (H, W): its size, its solidity and how much the frame cuts it."""
    mask = np.asarray(mask, dtype=bool)
    area_share = float(mask.mean())
    if not mask.any():
        return MaskQuality(0.0, 0.0, 0.0, 0.0, ("no food was found: the mask is empty",))
    contours, _ = cv2.findContours(mask.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    outline = np.concatenate(contours)
    hull_area = max(cv2.contourArea(cv2.convexHull(outline)), 1.0)
    solidity = min(1.0, float(mask.sum()) / hull_area)
    height, width = mask.shape
    xs, ys = outline[:, 0, 0], outline[:, 0, 1]
    on_edge = (xs == 0) | (ys == 0) | (xs == width - 1) | (ys == height - 1)
    edge_share = float(on_edge.mean())
    problems = []
    if area_share < AREA_SHARE[0]:
        problems.append(f"the food mask covers {area_share:.1%} of the photo: too little to be the food")
    if area_share > AREA_SHARE[1]:
        problems.append(f"the food mask covers {area_share:.0%} of the photo: more than a food")
    if solidity < MIN_SOLIDITY:
        problems.append(f"the food mask is ragged or split (solidity {solidity:.2f} < {MIN_SOLIDITY})")
    if edge_share > MAX_EDGE_SHARE:
        problems.append(f"{edge_share:.0%} of the food's outline lies on the photo's edge: the frame cuts it off")
    margins = [
        np.log(area_share / AREA_SHARE[0]) / np.log(AREA_SHARE[1] / AREA_SHARE[0]) * 2,
        np.log(AREA_SHARE[1] / area_share) / np.log(AREA_SHARE[1] / AREA_SHARE[0]) * 2,
        (solidity - MIN_SOLIDITY) / (1.0 - MIN_SOLIDITY),
        (MAX_EDGE_SHARE - edge_share) / MAX_EDGE_SHARE,
    ]
    score = float(np.clip(min(margins), 0.0, 1.0))
    return MaskQuality(score, area_share, solidity, edge_share, tuple(problems))


def box_category_guess(probe: CategoryProbe | None, features: np.ndarray, box, photo_shape) -> dict | None:
    """The box category probe's guess for the food in ``box`` (None without a probe)."""
    if probe is None:
        return None
    return probe.guess(box_feature(features, box, photo_shape))


def found_foods(boxes: Sequence[FoundBox], probe: CategoryProbe | None, features: np.ndarray, photo_shape) -> list[dict]:
    """The foods.json entries of the food finder's boxes, largest first, each with its category guess."""
    foods = []
    for found in boxes:
        entry = {"source": "found", "box": [round(v) for v in found.box], "score": round(found.score, 3)}
        guess = box_category_guess(probe, features, found.box, photo_shape)
        if guess is not None:
            entry["category_guess"] = guess
        foods.append(entry)
    return foods


def food_entry(foods_json: Mapping, unit: str, path: str = "") -> dict:
    """The unit's food in its photo's foods.json, with its number and the photo's count of foods."""
    foods = foods_json["foods"]
    _, index = unit_parts(unit)
    if index > len(foods):
        raise InputError(f"estimate {unit!r}: its photo shows {len(foods)} food(s)", path=path)
    return {**foods[index - 1], "index": index, "of": len(foods)}


def photo_foods(first: Mapping, others: Sequence[Mapping]) -> dict:
    """What the first food's answer says of its photo's foods: one entry per food (its answer's
    name, category, volume, mass and kcal, and its box) and their total."""
    foods = []
    for answer in (first, *others):
        found = answer.get("food_found") or {}
        foods.append(
            {
                "name": answer["name"],
                "category": answer["category"],
                "volume_ml": answer["volume_ml"],
                "interval_ml": answer.get("interval_ml"),
                "mass_g": answer.get("mass_g"),
                "kcal": answer["kcal"],
                "confident": answer["confident"],
                "box": found.get("box"),
                "score": found.get("score"),
            }
        )
    kcal = [f["kcal"] for f in foods]
    mass = [f["mass_g"] for f in foods]
    total = {
        "volume_ml": round(sum(f["volume_ml"] for f in foods), 1),
        "mass_g": None if None in mass else round(sum(mass), 1),
        "kcal": None if None in kcal else round(sum(kcal), 1),
    }
    return {"foods": foods, "total": total}
