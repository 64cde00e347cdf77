"""Finding a bank card in a photo: quadrilateral proposals, rectified and scored on what a frozen
encoder sees in them.

A card (ISO/IEC 7810 ID-1, 85.60 x 53.98 mm) is a flat rectangle: seen at a slant, a convex
quadrilateral. The outlines of the photo's edges and of its colour regions propose the quads
(each outline's polygon where it has four corners, else its rotated rectangle where it fills
it), at the sizes and side ratios a card takes. Each quad is warped to a card-shaped crop, long
side across, embedded by the frozen encoder, and scored by a logistic model fitted like the
coin detector's (:mod:`.coins`: its labels, weights and threshold rule), on the run's training
photos where the card's box is known (synthfood's ``photo.cards``).
"""

from __future__ import annotations

from contextlib import contextmanager
from dataclasses import dataclass, replace
from pathlib import Path
from typing import Iterator, Sequence

import cv2
import numpy as np

from .coins import (
    CoinDetector,
    Embed,
    PhotoProposals,
    box_iou,
    calibrated,
    fit_proposal_scorer,
    grown,
    labelled_proposals,
    load_detector,
    top_score,
    working_image,
)

#: A card's area as a share of the photo's: the range proposals are sought in.
AREA_SHARE = (0.001, 0.25)
#: The longer over the shorter pair of opposite sides: 1.59 square-on, from 1 (long side foreshortened)
#: to a sliver at a slant.
SIDE_RATIO = (1.0, 7.0)
#: A region's hull's area over its rotated rectangle's, for the rectangle to stand for it (a
#: card's near 1, a disc's pi/4).
MIN_FILL = 0.88
#: An outline's polygon is simplified to within each of these shares of its perimeter.
POLY_TOLERANCES = (0.03, 0.06, 0.1)
#: An outline's 4-corner polygon differs from its hull in area by this share at most (a disc's
#: inscribed square by 0.36).
MAX_POLY_MISFIT = 0.25
#: Colour regions: k-means clusters of the photo's Lab colours, at this long side (pixels).
REGION_CLUSTERS = 8
REGION_SIDE_PX = 320
REGION_SAMPLE = 4000
#: What stands out: the Lab distance to the median over this share of the long side, above each level.
CONTRAST_WINDOW = 0.15
CONTRAST_LEVELS = (12.0, 25.0)
#: Proposals kept (largest first), and the overlap (IoU of boxes) above which one repeats another.
MAX_PROPOSALS = 40
REPEAT_IOU = 0.75
#: Crops are card-shaped (pixels), with this margin (share of each side) around the quad.
CROP_W, CROP_H = 96, 64
CROP_MARGIN = 0.25  # the table around a card tells it from a flat patch of a food
#: Share of the training photos that may report a card apart from theirs at the chosen threshold.
MAX_FALSE_SHARE = 0.01
#: Folds of the training photos whose held-out scores bound the threshold from below.
HELD_OUT_FOLDS = 4


@dataclass(frozen=True)
class Card:
    """A found card: its box and quad (corners) in the photo's pixels, and its score (0..1)."""

    box: tuple[float, float, float, float]
    score: float
    quad: tuple[tuple[float, float], ...]

    @property
    def long_side_px(self) -> float:
        """The quad's longest side (pixels): the card's long side where it lies square-on."""
        corners = np.asarray(self.quad)
        return float(np.linalg.norm(corners - np.roll(corners, -1, axis=0), axis=1).max())

    def to_dict(self) -> dict:
        return {
            "box": [round(v, 1) for v in self.box],
            "score": round(self.score, 4),
            "quad": [[round(x, 1), round(y, 1)] for x, y in self.quad],
            "long_side_px": round(self.long_side_px, 1),
        }


@dataclass(frozen=True)
class CardDetector(CoinDetector):
    """The coin detector's parts (scorer, threshold, box scale) fitted on cards."""

    WHAT = "card detector"


def _ordered(quad: np.ndarray) -> np.ndarray:
    """The quad's corners counter-clockwise on screen, from the start of a long side."""
    centre = quad.mean(axis=0)
    quad = quad[np.argsort(np.arctan2(quad[:, 1] - centre[1], quad[:, 0] - centre[0]))]
    sides = np.linalg.norm(quad - np.roll(quad, -1, axis=0), axis=1)
    return quad if sides[0] + sides[2] >= sides[1] + sides[3] else np.roll(quad, -1, axis=0)


def _card_like(quad: np.ndarray, photo_area: float) -> bool:
    """Whether a convex quad has a card's size and side ratio."""
    if not cv2.isContourConvex(quad.astype(np.float32).reshape(-1, 1, 2)):
        return False
    area = cv2.contourArea(quad.astype(np.float32))
    if not AREA_SHARE[0] * photo_area <= area <= AREA_SHARE[1] * photo_area:
        return False
    sides = np.linalg.norm(quad - np.roll(quad, -1, axis=0), axis=1)
    pairs = sorted((sides[0] + sides[2], sides[1] + sides[3]))
    return pairs[0] > 0 and SIDE_RATIO[0] <= pairs[1] / pairs[0] <= SIDE_RATIO[1]


def _outline_quads(contour: np.ndarray) -> list[np.ndarray]:
    """The quads one outline stands for: its 4-corner polygon, and its rotated rectangle where
    the outline fills that."""
    quads = []
    hull = cv2.convexHull(contour)
    hull_area = cv2.contourArea(hull)
    for tolerance in POLY_TOLERANCES:
        poly = cv2.approxPolyDP(hull, tolerance * cv2.arcLength(hull, True), True)
        if len(poly) == 4:
            if hull_area > 0 and abs(cv2.contourArea(poly) / hull_area - 1.0) <= MAX_POLY_MISFIT:
                quads.append(poly.reshape(4, 2).astype(np.float64))
            break
    rect = cv2.minAreaRect(contour)
    if rect[1][0] * rect[1][1] > 0 and hull_area >= MIN_FILL * rect[1][0] * rect[1][1]:
        quads.append(cv2.boxPoints(rect).astype(np.float64))
    return quads


def _edge_outlines(lab: np.ndarray) -> list[np.ndarray]:
    """Outlines of the closed edges of the photo: Canny on its lightness and on its two colour
    axes (a card may differ from the table in hue alone), gaps of a pixel closed."""
    edges = np.zeros(lab.shape[:2], np.uint8)
    for channel, gain in ((0, 1.0), (1, 3.0), (2, 3.0)):
        stretched = np.clip((lab[..., channel].astype(np.float32) - 128.0) * gain + 128.0, 0, 255).astype(np.uint8)
        edges |= cv2.Canny(stretched if channel else lab[..., 0], 30, 90)
    edges = cv2.morphologyEx(edges, cv2.MORPH_CLOSE, np.ones((3, 3), np.uint8))
    contours, _ = cv2.findContours(edges, cv2.RETR_LIST, cv2.CHAIN_APPROX_SIMPLE)
    return list(contours)


def _region_outlines(lab: np.ndarray) -> list[np.ndarray]:
    """Outlines of the photo's colour regions (k-means of Lab colours, seeded), in ``lab``'s pixels."""
    height, width = lab.shape[:2]
    factor = min(1.0, REGION_SIDE_PX / max(height, width))
    small = cv2.resize(lab, (max(1, round(width * factor)), max(1, round(height * factor))), interpolation=cv2.INTER_AREA)
    lab = small.reshape(-1, 3).astype(np.float32)
    cv2.setRNGSeed(0)  # k-means starts from seeded centres: the same photo, the same proposals
    criteria = (cv2.TERM_CRITERIA_EPS + cv2.TERM_CRITERIA_MAX_ITER, 10, 1.0)
    step = max(1, len(lab) // REGION_SAMPLE)  # the centres from a regular sample of the pixels, for speed
    _, _, centres = cv2.kmeans(lab[::step], REGION_CLUSTERS, None, criteria, 1, cv2.KMEANS_PP_CENTERS)
    labels = ((lab[:, None, :] - centres[None]) ** 2).sum(axis=2).argmin(axis=1).reshape(small.shape[:2])
    min_area = 0.5 * AREA_SHARE[0] * labels.size
    outlines = []
    for k in range(REGION_CLUSTERS):
        region = cv2.morphologyEx((labels == k).astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
        contours, _ = cv2.findContours(region, cv2.RETR_CCOMP, cv2.CHAIN_APPROX_SIMPLE)
        outlines += [(c / factor).astype(np.float32) for c in contours if len(c) >= 4 and cv2.contourArea(c) >= min_area]
    return outlines


def _contrast_outlines(lab: np.ndarray) -> list[np.ndarray]:
    """Outer outlines of what stands out from its surroundings (the Lab distance to a wide median,
    colour weighted up), at two levels: a striped card is one blob here, where its colours part."""
    size = 2 * round(CONTRAST_WINDOW * max(lab.shape[:2]) / 2) + 1
    background = cv2.medianBlur(lab, size)
    difference = (lab.astype(np.float32) - background.astype(np.float32)) * np.float32([1.0, 2.0, 2.0])
    distance = np.sqrt((difference**2).sum(axis=2))
    outlines = []
    for level in CONTRAST_LEVELS:
        blobs = cv2.morphologyEx((distance > level).astype(np.uint8), cv2.MORPH_OPEN, np.ones((3, 3), np.uint8))
        contours, _ = cv2.findContours(blobs, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
        outlines += list(contours)
    return outlines


def propose(rgb: np.ndarray) -> np.ndarray:
    """(n, 4, 2) card-like quads (working pixels, ordered by :func:`_ordered`), largest first
    (a card is among the larger things on a table; the many small quads of a pattern are not)."""
    photo_area = float(rgb.shape[0] * rgb.shape[1])
    quads = []
    lab = cv2.cvtColor(cv2.GaussianBlur(rgb, (0, 0), 1.0), cv2.COLOR_RGB2Lab)  # smoothed: sensor noise
    for contour in _edge_outlines(lab) + _region_outlines(lab) + _contrast_outlines(lab):
        if cv2.contourArea(contour.astype(np.float32)) < 0.5 * AREA_SHARE[0] * photo_area:
            continue
        quads += [q for q in _outline_quads(contour.astype(np.float32)) if _card_like(q, photo_area)]
    quads.sort(key=lambda q: -cv2.contourArea(q.astype(np.float32)))
    kept: list[np.ndarray] = []
    boxes: list[np.ndarray] = []
    for quad in quads:
        box = quad_box(quad)
        if boxes and box_iou(box, np.array(boxes)).max() > REPEAT_IOU:
            continue
        kept.append(_ordered(quad))
        boxes.append(box)
        if len(kept) == MAX_PROPOSALS:
            break
    return np.asarray(kept, dtype=np.float64).reshape(-1, 4, 2)


def quad_box(quad: np.ndarray) -> np.ndarray:
    """The box ``x0,y0,x1,y1`` around a quad's corners."""
    return np.concatenate([quad.min(axis=0), quad.max(axis=0)])


def crops(rgb: np.ndarray, quads: np.ndarray) -> np.ndarray:
    """(n, CROP_H, CROP_W, 3) uint8: each quad warped square-on, long side across, with a margin."""
    out = np.zeros((len(quads), CROP_H, CROP_W, 3), dtype=np.uint8)
    target = np.float32([[0, 0], [CROP_W, 0], [CROP_W, CROP_H], [0, CROP_H]])
    for i, quad in enumerate(quads):
        centre = quad.mean(axis=0)
        source = (centre + (quad - centre) * (1.0 + 2.0 * CROP_MARGIN)).astype(np.float32)
        warp = cv2.getPerspectiveTransform(source, target)
        out[i] = cv2.warpPerspective(rgb, warp, (CROP_W, CROP_H), flags=cv2.INTER_LINEAR, borderMode=cv2.BORDER_REFLECT)
    return out


@dataclass(frozen=True)
class CardProposals:
    """One photo's quads (photo px) beside their features and labels (:class:`.coins.PhotoProposals`)."""

    labelled: PhotoProposals
    quads: np.ndarray  # (n, 4, 2)


@contextmanager
def _one_cv_thread() -> Iterator[None]:
    """OpenCV on one thread: on images this small its thread pool costs more than it saves (a
    colour conversion took 40 times as long on a busy 2-core machine); restored afterwards."""
    before = cv2.getNumThreads()
    cv2.setNumThreads(1)
    try:
        yield
    finally:
        cv2.setNumThreads(before)


def photo_proposals(photo: np.ndarray, embed: Embed, card_box: Sequence[float] | None = None) -> CardProposals:
    """Propose quads in ``photo`` (RGB uint8), embed them, and label them against ``card_box``."""
    rgb, factor = working_image(photo[..., :3])
    with _one_cv_thread():
        quads = propose(rgb)
        cropped = crops(rgb, quads)
    features = np.asarray(embed(cropped), dtype=np.float64) if len(quads) else np.zeros((0, 0))
    quads = quads / factor
    boxes = np.array([quad_box(q) for q in quads]).reshape(-1, 4)
    return CardProposals(labelled_proposals(features, boxes, card_box), quads)


def fit_card_detector(photos: Sequence[PhotoProposals], l2: float = 0.01) -> CardDetector:
    """The card scorer and its threshold, fitted on training photos as the coin detector is
    (:func:`.coins.fit_detector`), at most ``MAX_FALSE_SHARE`` of them reporting a card apart
    from theirs, and no lower than the same rule gives on held-out photos
    (:func:`held_out_threshold`)."""
    model = fit_proposal_scorer(photos, ("other", "card"), l2)
    floor, held_out = held_out_threshold(photos, l2)
    detector = calibrated(CardDetector(model, 0.5, {}), photos, "card", MAX_FALSE_SHARE, floor)
    return replace(detector, info={**detector.info, **held_out})


def held_out_threshold(photos: Sequence[PhotoProposals], l2: float, folds: int = HELD_OUT_FOLDS) -> tuple[float, dict]:
    """The threshold rule on scores of photos held out of the fit (contiguous blocks of the
    frame sheet, so mostly whole items): the fit's own photos score too well apart from their
    cards to set it alone. Returns it (0.5 where no fold can be fitted) and its figures."""
    apart, found = [], []
    for held in np.array_split(np.arange(len(photos)), folds):
        rest = [p for i, p in enumerate(photos) if not held[0] <= i <= held[-1]] if len(held) else []
        if not len(held) or not any(p.matches.any() for p in rest if len(p.features)):
            continue
        detector = CardDetector(fit_proposal_scorer(rest, ("other", "card"), l2), 0.5, {})
        apart += [top_score(detector, photos[i], photos[i].apart)[0] for i in held]
        found += [top_score(detector, photos[i]) for i in held if photos[i].target is not None]
    if not apart:
        return 0.5, {"held_out_threshold": None}
    threshold = float(max(0.5, np.quantile(apart, 1.0 - MAX_FALSE_SHARE, method="higher") + 1e-6))
    share = float(np.mean([s >= threshold and on for s, on in found])) if found else None
    return threshold, {"held_out_threshold": threshold, "held_out_found_share": share}


def find_cards(photo: np.ndarray, detector: CardDetector, embed: Embed, keep: int = 3) -> list[Card]:
    """The quads in ``photo`` scored as cards, at or above the threshold, best first (an
    overlapping worse one dropped), boxes and corners in the photo's pixels."""
    found = photo_proposals(photo, embed)
    if not len(found.labelled.features):
        return []
    scores = detector.scores(found.labelled.features)
    cards: list[Card] = []
    for i in np.argsort(-scores, kind="stable"):
        if scores[i] < detector.threshold or len(cards) == keep:
            break
        box = grown(found.labelled.boxes[i], detector.box_scale)
        if cards and box_iou(box, np.array([c.box for c in cards])).max() > 0.3:
            continue
        quad = tuple((float(x), float(y)) for x, y in found.quads[i])
        cards.append(Card(box=tuple(float(v) for v in box), score=float(scores[i]), quad=quad))
    return cards


def load_card_detector(path: str | Path) -> tuple[CardDetector | None, str]:
    """The card detector of ``path`` (rule train_card_finder's file), or None and the file's
    reason where it was not fitted; a file that is neither is an error naming it."""
    return load_detector(path, CardDetector, "train_card_finder")


def metres_per_pixel_of_quad(card: Card, long_side_m: float) -> float:
    """The scale at the card from its quad's longest side (exact for a card square to the
    camera; the box's longer side overstates a card turned in the photo, up to 1.16 times at 45 degrees)."""
    return long_side_m / max(card.long_side_px, 1e-9)

