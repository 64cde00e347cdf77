"""Finding the coin in a photo: circle proposals, scored on their shape or on what a frozen
encoder sees in them.

A coin is a small disc with a sharp, closed rim. Hough circles propose the discs of a photo at
the sizes a coin takes there, and each proposal's rim is refined to the ellipse that fits it
best (a coin seen at a slant). Each proposal is described either by its shape (``"shape"``,
:func:`shape_features`: how strong, closed and radial its rim is, how even its inside and its
surround are) or by a frozen ImageNet encoder's embedding of a crop around it (``"embedding"``:
``embed``, any function of (n, CROP_PX, CROP_PX, 3) uint8 crops), or both. A logistic model
fitted on the run's training photos, where the coin's box is known exactly (synthfood) or
annotated (ECUSTFD), scores them. The best proposal is the coin when its score clears the
threshold chosen on the same photos, so that photos without a coin rarely report one.

The shape features carry over from rendered photos to real ones, where the embedding does not
(docs/experiments.md#a-coin-by-its-shape).
"""

from __future__ import annotations

import math
from dataclasses import dataclass, replace
from typing import Callable, ClassVar, Sequence

import cv2
import numpy as np
from scipy.ndimage import map_coordinates

from ..errors import InputError
from ..io import read_json
from .logistic import Logistic, fit_logistic, photo_balanced_weights

#: The detector works on the photo resized to at most this long side (pixels).
WORK_SIDE_PX = 640
#: A coin's radius as a share of the photo's long side: the range proposals are sought in.
RADIUS_SHARE = (0.008, 0.07)
MIN_RADIUS_PX = 3
#: Proposals kept per radius band (three bands, geometric), strongest Hough votes first.
PER_BAND = 24
#: The rim is searched at these multiples of the proposal's radius (tolerates ellipses, errors).
RIM_STEPS = np.linspace(0.7, 1.2, 6)
RIM_ANGLES = 48
#: A proposal matches the true coin when their boxes overlap by this IoU (training labels).
MATCH_IOU = 0.5
#: Share of the coinless training photos that may report a coin at the chosen threshold.
MAX_FALSE_SHARE = 0.01
#: Proposals are cropped this wide (pixels), with this margin around the disc (x its radius).
CROP_PX = 64
CROP_MARGIN = 1.5

Embed = Callable[[np.ndarray], np.ndarray]  # (n, CROP_PX, CROP_PX, 3) uint8 -> (n, d) features

#: What describes a proposal to the scorer (find.coin_features).
FEATURE_KINDS = ("shape", "embedding", "both")
#: Rings (x the proposal's radius) where its inside and its surround are sampled.
INSIDE_RINGS = np.linspace(0.1, 0.6, 4)
SURROUND_RINGS = np.linspace(1.3, 1.6, 3)


@dataclass(frozen=True)
class Coin:
    """A found coin: its box in the photo's pixels and the detector's score (0..1)."""

    box: tuple[float, float, float, float]
    score: float

    def to_dict(self) -> dict:
        return {"box": [round(v, 1) for v in self.box], "score": round(self.score, 4)}


@dataclass(frozen=True)
class CoinDetector:
    """The fitted scorer of proposals and the score a coin must reach to be reported."""

    WHAT: ClassVar[str] = "coin detector"  # what the errors call it (find.cards subclasses it)

    model: Logistic
    threshold: float
    info: dict
    #: Found boxes are grown by this about their centre: the training boxes' median size over the
    #: found ones, so that found coins follow the convention the coin-scaled fits were made with.
    box_scale: float = 1.0
    features: str = "embedding"  # one of FEATURE_KINDS: what the scorer was fitted on

    def to_dict(self) -> dict:
        return {
            "model": self.model.to_dict(), "threshold": self.threshold, "box_scale": self.box_scale,
            "features": self.features, **self.info,
        }

    @classmethod
    def from_dict(cls, data: dict) -> "CoinDetector":
        if data.get("model") is None:
            raise ValueError(f"the {cls.WHAT} was not fitted: {data.get('reason', 'no reason recorded')}")
        info = {k: v for k, v in data.items() if k not in ("model", "threshold", "box_scale", "features")}
        features = str(data.get("features", "embedding"))
        if features not in FEATURE_KINDS:
            raise ValueError(f"features {features!r} is none of {FEATURE_KINDS}")
        return cls(Logistic.from_dict(data["model"]), float(data["threshold"]), info, float(data.get("box_scale", 1.0)), features)

    def scores(self, features: np.ndarray) -> np.ndarray:
        return self.model.probabilities(features)[:, 1]


def load_detector(path, cls: type[CoinDetector] = CoinDetector, rule: str = "train_coin_finder") -> tuple[CoinDetector | None, str]:
    """The ``cls`` detector of ``path`` (rule ``rule``'s file), or None and the file's reason where
    it was not fitted; a file that is neither is an error naming it."""
    fitted = read_json(path, cls.WHAT)
    if not isinstance(fitted, dict) or "model" not in fitted:
        raise InputError(f"{path}: not a {cls.WHAT} (no 'model' key); rerun rule {rule}", path=path)
    if fitted["model"] is None:
        return None, str(fitted.get("reason", "no reason recorded"))
    try:
        return cls.from_dict(fitted), ""
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(f"{path}: invalid {cls.WHAT} ({exc}); rerun rule {rule}", path=path) from exc


def working_image(photo: np.ndarray) -> tuple[np.ndarray, float]:
    """The photo at the detector's working size, and the factor (working px per photo px)."""
    height, width = photo.shape[:2]
    factor = min(1.0, WORK_SIDE_PX / max(height, width))
    if factor < 1.0:
        photo = cv2.resize(photo, (round(width * factor), round(height * factor)), interpolation=cv2.INTER_AREA)
    return photo, factor


def propose(rgb: np.ndarray) -> np.ndarray:
    """(n, 3) proposals ``cx, cy, r`` (working pixels), each band's strongest Hough votes first."""
    grey = cv2.GaussianBlur(cv2.cvtColor(rgb, cv2.COLOR_RGB2GRAY), (0, 0), 1.0)
    long_side = max(grey.shape)
    r_min = max(MIN_RADIUS_PX, round(RADIUS_SHARE[0] * long_side))
    r_max = max(r_min + 3, round(RADIUS_SHARE[1] * long_side))
    edges = np.geomspace(r_min, r_max, 4).round().astype(int)
    found = []
    for low, high in zip(edges[:-1], edges[1:]):
        circles = cv2.HoughCircles(
            grey, cv2.HOUGH_GRADIENT, dp=1, minDist=max(2, int(low)), param1=100, param2=8,
            minRadius=int(low), maxRadius=int(high),
        )
        if circles is None:
            continue
        found.append(circles[0, :PER_BAND, :3])
    return np.concatenate(found) if found else np.zeros((0, 3))


def _samples(image: np.ndarray, xs: np.ndarray, ys: np.ndarray) -> np.ndarray:
    return map_coordinates(image, [ys.ravel(), xs.ravel()], order=1, mode="nearest").reshape(xs.shape)


@dataclass(frozen=True)
class _Gradients:
    """A photo's lightness, its gradient and its chroma (Lab), as the rim and shape measures read them."""

    lightness: np.ndarray
    gx: np.ndarray
    gy: np.ndarray
    chroma: np.ndarray
    typical: float  # the photo's mean gradient magnitude, plus a floor: rims are measured against it

    @classmethod
    def of(cls, rgb: np.ndarray) -> "_Gradients":
        lab = cv2.cvtColor(rgb.astype(np.float32) / 255.0, cv2.COLOR_RGB2Lab)
        lightness = cv2.GaussianBlur(lab[..., 0], (0, 0), 1.0)
        gx, gy = cv2.Sobel(lightness, cv2.CV_32F, 1, 0) / 8.0, cv2.Sobel(lightness, cv2.CV_32F, 0, 1) / 8.0
        return cls(lightness, gx, gy, np.hypot(lab[..., 1], lab[..., 2]), float(np.hypot(gx, gy).mean()) + 0.5)


_THETA = np.linspace(0, 2 * math.pi, RIM_ANGLES, endpoint=False)
_COS, _SIN = np.cos(_THETA), np.sin(_THETA)


def _rim(grad: _Gradients, cx: float, cy: float, r: float):
    """The rim of one proposal: at each angle, the step of ``RIM_STEPS`` where the radial
    gradient is strongest on the side (darker or brighter inside) that most of the rim takes.
    Returns (points, strength over the typical gradient, tangential gradient there, steps)."""
    rx, ry = cx + np.outer(RIM_STEPS * r, _COS), cy + np.outer(RIM_STEPS * r, _SIN)
    sx, sy = _samples(grad.gx, rx, ry), _samples(grad.gy, rx, ry)
    radial = sx * _COS + sy * _SIN
    sign = 1.0 if np.median(radial) >= 0 else -1.0
    at = (np.argmax(sign * radial, axis=0), np.arange(RIM_ANGLES))
    points = np.column_stack([rx[at], ry[at]]).astype(np.float32)
    tangential = np.abs(sy * _COS - sx * _SIN)[at]
    return points, sign * radial[at] / grad.typical, tangential / grad.typical, RIM_STEPS[at[0]]


def rim_boxes(rims: Sequence[tuple], proposals: np.ndarray) -> np.ndarray:
    """(n, 4) boxes ``x0,y0,x1,y1`` (working px): each proposal's rim (:func:`_rim`), refined to
    the ellipse fitted to its strong points."""
    boxes = [_rim_box(points, strength > 2.0, cx, cy, r) for (points, strength, _, _), (cx, cy, r) in zip(rims, proposals)]
    return np.asarray(boxes, dtype=np.float64).reshape(-1, 4)


def shape_features(grad: _Gradients, rims: Sequence[tuple], proposals: np.ndarray) -> np.ndarray:
    """(n, 11) descriptions of the proposals by their shape, free of the photo's size and look:
    the rim's median strength (log), the shares of its angles with a strong and a very strong
    edge, the spread of its radius, its median tangential gradient (log: a real rim has little),
    the lightness spread inside and around it, the inside's lightness against the surround's,
    and the chroma inside, around, and its spread inside (coins are grey metal)."""
    rows = []
    for (_, strength, tangential, steps), (cx, cy, r) in zip(rims, proposals):
        inside = [_samples(m, cx + np.outer(INSIDE_RINGS * r, _COS), cy + np.outer(INSIDE_RINGS * r, _SIN)) for m in (grad.lightness, grad.chroma)]
        around = [_samples(m, cx + np.outer(SURROUND_RINGS * r, _COS), cy + np.outer(SURROUND_RINGS * r, _SIN)) for m in (grad.lightness, grad.chroma)]
        rows.append([
            np.log1p(max(np.median(strength), 0.0)), np.mean(strength > 2.0), np.mean(strength > 4.0),
            np.std(steps), np.log1p(np.median(tangential)),
            inside[0].std() / 100, around[0].std() / 100, (inside[0].mean() - around[0].mean()) / 100,
            inside[1].mean() / 100, around[1].mean() / 100, inside[1].std() / 100,
        ])
    return np.asarray(rows, dtype=np.float64).reshape(-1, 11)


def _rim_box(points: np.ndarray, strong: np.ndarray, cx: float, cy: float, r: float) -> list[float]:
    """The box of the ellipse fitted to the strong rim points, or the circle's where that fails."""
    circle = [cx - r, cy - r, cx + r, cy + r]
    if strong.sum() < 12:
        return circle
    (ex, ey), (d1, d2), angle = cv2.fitEllipse(points[strong])
    if not (0.5 * r < min(d1, d2) / 2 and max(d1, d2) / 2 < 1.4 * r and math.hypot(ex - cx, ey - cy) < 0.4 * r):
        return circle
    a, b, phi = d1 / 2, d2 / 2, math.radians(angle)
    half_w = math.sqrt((a * math.cos(phi)) ** 2 + (b * math.sin(phi)) ** 2)
    half_h = math.sqrt((a * math.sin(phi)) ** 2 + (b * math.cos(phi)) ** 2)
    return [ex - half_w, ey - half_h, ex + half_w, ey + half_h]


def crops(rgb: np.ndarray, proposals: np.ndarray) -> np.ndarray:
    """(n, CROP_PX, CROP_PX, 3) uint8: each proposal's disc with ``CROP_MARGIN`` around it."""
    out = np.zeros((len(proposals), CROP_PX, CROP_PX, 3), dtype=np.uint8)
    for i, (cx, cy, r) in enumerate(proposals):
        half = r * CROP_MARGIN
        zoom = CROP_PX / (2.0 * half)
        warp = np.float32([[zoom, 0, -(cx - half) * zoom], [0, zoom, -(cy - half) * zoom]])
        out[i] = cv2.warpAffine(rgb, warp, (CROP_PX, CROP_PX), flags=cv2.INTER_AREA, borderMode=cv2.BORDER_REFLECT)
    return out


def box_iou(box: Sequence[float], others: np.ndarray) -> np.ndarray:
    """IoU of one box ``x0,y0,x1,y1`` with each row of ``others`` (n, 4)."""
    others = np.asarray(others, dtype=np.float64).reshape(-1, 4)
    ix = np.clip(np.minimum(box[2], others[:, 2]) - np.maximum(box[0], others[:, 0]), 0, None)
    iy = np.clip(np.minimum(box[3], others[:, 3]) - np.maximum(box[1], others[:, 1]), 0, None)
    inter = ix * iy
    area = (box[2] - box[0]) * (box[3] - box[1])
    areas = (others[:, 2] - others[:, 0]) * (others[:, 3] - others[:, 1])
    return inter / np.maximum(area + areas - inter, 1e-9)


@dataclass(frozen=True)
class PhotoProposals:
    """One photo's proposals: their features, boxes (photo px), and how they lie to the true
    object (the coin here, the card in :mod:`.cards`)."""

    features: np.ndarray  # (n, d) embeddings of the crops
    boxes: np.ndarray  # (n, 4)
    matches: np.ndarray  # bool (n,): IoU >= MATCH_IOU with the object (all False without one)
    apart: np.ndarray  # bool (n,): does not touch the object (all True without one)
    target: tuple[float, float, float, float] | None  # the true object's box


def labelled_proposals(features: np.ndarray, boxes: np.ndarray, target_box: Sequence[float] | None) -> PhotoProposals:
    """A photo's proposals labelled against ``target_box`` (None: the photo shows no such object)."""
    overlap = np.zeros(len(boxes)) if target_box is None or not len(boxes) else box_iou(target_box, boxes)
    target = None if target_box is None else tuple(float(v) for v in target_box)
    return PhotoProposals(features, boxes, overlap >= MATCH_IOU, overlap == 0, target)


def photo_proposals(photo: np.ndarray, embed: Embed | None, coin_box: Sequence[float] | None = None, features: str = "embedding") -> PhotoProposals:
    """Propose discs in ``photo`` (RGB uint8), describe them (``features``, one of
    ``FEATURE_KINDS``; ``embed`` is only called for an embedding), and label them against ``coin_box``."""
    if features not in FEATURE_KINDS:
        raise ValueError(f"coin features {features!r}: expected one of {FEATURE_KINDS}")
    rgb, factor = working_image(photo[..., :3])
    proposals = propose(rgb)
    grad = _Gradients.of(rgb)
    rims = [_rim(grad, cx, cy, r) for cx, cy, r in proposals]  # read once: the boxes and the shape share them
    boxes = rim_boxes(rims, proposals) / factor
    if not len(proposals):
        return labelled_proposals(np.zeros((0, 0)), boxes, coin_box)
    parts = []
    if features in ("shape", "both"):
        parts.append(shape_features(grad, rims, proposals))
    if features in ("embedding", "both"):
        parts.append(np.asarray(embed(crops(rgb, proposals)), dtype=np.float64))
    return labelled_proposals(np.hstack(parts), boxes, coin_box)


def fit_detector(photos: Sequence[PhotoProposals], l2: float = 0.01, features: str = "embedding") -> CoinDetector:
    """Fit the proposal scorer on training photos and choose the reporting threshold.

    Positives are the proposals that match a photo's coin; each photo's proposals weigh as
    much in total as another's, and the positives as much as the rest. The threshold is the
    lowest score (at least 0.5) that at most ``MAX_FALSE_SHARE`` of the photos reach with their
    best proposal apart from the coin: each photo less its coin stands for a coinless photo of
    the same camera and table, so that a dataset whose every photo shows a coin sets it too.
    """
    model = fit_proposal_scorer(photos, ("other", "coin"), l2)
    return calibrated(CoinDetector(model, 0.5, {}, features=features), photos, "coin", MAX_FALSE_SHARE)


def fit_proposal_scorer(photos: Sequence[PhotoProposals], classes: tuple[str, str], l2: float) -> Logistic:
    """The logistic scorer of proposals: positives those on the photo's object, each photo's
    proposals weighing as much as another's, the positives as much as the rest."""
    usable = [p for p in photos if len(p.features)]
    if not any(p.matches.any() for p in usable):
        raise ValueError(f"no training photo has a proposal on its {classes[1]}: cannot fit a {classes[1]} detector")
    features = np.concatenate([p.features for p in usable])
    labels = [p.matches.astype(np.int64) for p in usable]
    return fit_logistic(features, np.concatenate(labels), classes, l2=l2, sample_weight=photo_balanced_weights(labels))


def calibrated(
    detector: CoinDetector, photos: Sequence[PhotoProposals], noun: str, max_false_share: float, floor: float = 0.5
):
    """``detector`` with its threshold (the lowest score, at least ``floor``, that at most
    ``max_false_share`` of the photos reach apart from their object), box scale and the
    training photos' figures, named after ``noun`` (coin, card)."""
    apart = np.array([top_score(detector, p, p.apart)[0] for p in photos])
    threshold = float(max(floor, np.quantile(apart, 1.0 - max_false_share, method="higher") + 1e-6))
    shown = [p for p in photos if p.target is not None]
    best = [top_score(detector, p) for p in shown]
    absent = [top_score(detector, p)[0] for p in photos if p.target is None]
    info = {
        "photos": len(photos),
        f"photos_with_{noun}": len(best),
        f"proposed_on_{noun}": int(sum(p.matches.any() for p in photos)),
        "train_found_share": float(np.mean([s >= threshold and on for s, on in best])) if best else None,
        "train_false_share": float(np.mean(np.array(absent) >= threshold)) if absent else None,
        f"train_false_share_apart_from_{noun}": float(np.mean(apart >= threshold)),
    }
    return replace(detector, threshold=threshold, info=info, box_scale=box_scale_of(detector, shown))


def _size(box: Sequence[float]) -> float:
    return math.sqrt(max(box[2] - box[0], 1e-9) * max(box[3] - box[1], 1e-9))


def box_scale_of(detector: CoinDetector, photos: Sequence[PhotoProposals]) -> float:
    """Median of the true box's size over the found one's, where the best proposal is on the object."""
    ratios = []
    for photo in photos:
        if len(photo.features):
            top = int(np.argmax(detector.scores(photo.features)))
            if photo.matches[top]:
                ratios.append(_size(photo.target) / _size(photo.boxes[top]))
    return float(np.median(ratios)) if ratios else 1.0


def grown(box: Sequence[float], factor: float) -> tuple[float, float, float, float]:
    cx, cy = (box[0] + box[2]) / 2, (box[1] + box[3]) / 2
    half_w, half_h = (box[2] - box[0]) / 2 * factor, (box[3] - box[1]) / 2 * factor
    return (cx - half_w, cy - half_h, cx + half_w, cy + half_h)


def top_score(detector: CoinDetector, photo: PhotoProposals, among: np.ndarray | None = None) -> tuple[float, bool]:
    """(top score, whether that proposal is on the object) among ``among`` (all proposals by default).

    Any scorer with ``scores(features)`` and any photo with ``features`` and ``matches`` will do:
    the plate scorer's candidates are ranked the same way."""
    keep = np.ones(len(photo.features), dtype=bool) if among is None else among
    if not keep.any():
        return 0.0, False
    scores = detector.scores(photo.features[keep])
    top = int(np.argmax(scores))
    return float(scores[top]), bool(photo.matches[keep][top])


def coin_candidates(photo: np.ndarray, detector: CoinDetector, embed: Embed | None, keep: int = 3) -> list[Coin]:
    """The ``keep`` best scoring discs in ``photo``, best first, whatever their score (boxes in the
    photo's pixels); a proposal overlapping a better one is dropped."""
    found = photo_proposals(photo, embed, features=detector.features)
    if not len(found.features):
        return []
    scores = detector.scores(found.features)
    coins: list[Coin] = []
    for i in np.argsort(-scores, kind="stable"):
        if len(coins) == keep:
            break
        box = grown(found.boxes[i], detector.box_scale)
        if coins and box_iou(box, np.array([c.box for c in coins])).max() > 0.3:
            continue
        coins.append(Coin(box=box, score=float(scores[i])))
    return coins


def find_coins(photo: np.ndarray, detector: CoinDetector, embed: Embed | None, keep: int = 3) -> list[Coin]:
    """The discs in ``photo`` scored as coins, best first: the :func:`coin_candidates` at or
    above the detector's threshold."""
    return [c for c in coin_candidates(photo, detector, embed, keep) if c.score >= detector.threshold]


def load_gated_detector(path) -> CoinDetector | None:
    """The coin detector that train_coin_finder fitted but did not trust with a scale on its own
    (``"fitted"`` beside ``"model": null``), or None: its candidates may still be cross-checked."""
    data = read_json(path, CoinDetector.WHAT)
    fitted = data.get("fitted")
    # the file names its encoder beside the model (rule train_coin_finder)
    return CoinDetector.from_dict({"encoder": data.get("encoder"), **fitted}) if isinstance(fitted, dict) else None
