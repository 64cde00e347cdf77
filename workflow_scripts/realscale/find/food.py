"""Is the food mask plausibly one food? Checks and a score, so that a bad mask never gives a
confident number.

The bounds were read off the box-prompted GrabCut masks of ECUSTFD's staged photos (solidity:
1st percentile 0.75, median 0.99; area: 1.2–33% of the photo) and are set wide of them.
"""

from __future__ import annotations

from dataclasses import dataclass

import cv2
import numpy as np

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


def several_foods_warning(food_found: dict, to_original: float = 1.0) -> list[str]:
    """The warning of a photo in which the food finder found more foods than the one estimated;
    ``to_original`` turns the prepared photo's pixels into the original photo's."""
    others = food_found.get("others") or []
    if not others:
        return []
    boxes = "; ".join(",".join(str(round(v * to_original)) for v in other["box"]) for other in others)
    return [
        f"the photo shows {len(others) + 1} foods: this estimate is of the largest only. To estimate another, copy "
        f"the photo under a new name with that food's box beside it as <new name>.box.txt ({boxes})"
    ]
