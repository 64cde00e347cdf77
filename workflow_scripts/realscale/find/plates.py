"""Scoring the plate under the food, so that a plate is reported only where there is one.

The geometric plate finder (:mod:`realscale.segment.plates`) proposes every bright, uniformly
coloured ellipse with something on it, and the widest is the plate. A bare table, a plastic box
or a sheet of paper can pass those tests too; a plate found where there is none gives a scale
that is wrong by the ratio of the two sizes. A logistic model on what the finder measures of each
candidate (its size, the share of it the food holds, the contrast of its edge, its colour, the
fit of its ellipse), fitted on the run's training photos where the true plate is known
(synthfood's plate masks), scores the candidates. The best scoring candidate is the plate when
its score clears a threshold chosen on the same photos, so that photos without a plate rarely
report one.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from pathlib import Path
from typing import Sequence

import cv2
import numpy as np

from ..errors import InputError
from ..io import load_image, read_json, save_image
from ..segment.config import DEFAULT_SEGMENT_CONFIG, SegmentConfig
from ..segment.image import load_small, upsample
from ..segment.plates import CANDIDATE_FEATURES, Plate, PlateCandidate, plate_candidates, plate_in_photo, widest_plate
from .coins import top_score
from .logistic import Logistic, fit_logistic, photo_balanced_weights

#: What the scorer reads of CANDIDATE_FEATURES: not the colour, since synthfood's plates are all
#: white and ECUSTFD's red plate would then look like a food.
SCORED_FEATURES = ("major_share", "ellipse_share", "held_share", "contrast", "lightness", "aspect", "fit", "border_share")
_COLUMNS = [CANDIDATE_FEATURES.index(name) for name in SCORED_FEATURES]

#: A candidate is the true plate where its ellipse holds this share of the plate's visible pixels ...
MATCH_COVER = 0.8
#: ... and this share of its ellipse, less the food, is the plate.
MATCH_PURITY = 0.7
#: A candidate holding less than this share of the plate's visible pixels is something else (a
#: food, a patch of table); one between is the plate with a wrong outline, and trains neither way.
APART_COVER = 0.2
#: Share of the training photos that may report a plate that is not there at the threshold.
MAX_FALSE_SHARE = 0.02


@dataclass(frozen=True)
class PlatePhoto:
    """One training photo's candidates: their features, and whether each is the true plate."""

    features: np.ndarray  # (n, len(CANDIDATE_FEATURES))
    matches: np.ndarray  # bool (n,): the true plate
    apart: np.ndarray  # bool (n,): not the plate at all (all True without one)
    has_plate: bool


@dataclass(frozen=True)
class PlateScorer:
    """The fitted scorer of candidates and the score a plate must reach to be reported."""

    model: Logistic
    threshold: float
    info: dict

    def to_dict(self) -> dict:
        return {"model": self.model.to_dict(), "threshold": self.threshold, "features": list(SCORED_FEATURES), **self.info}

    @classmethod
    def from_dict(cls, data: dict) -> "PlateScorer":
        if data.get("model") is None:
            raise ValueError(f"the plate scorer was not fitted: {data.get('reason', 'no reason recorded')}")
        if list(data.get("features", [])) != list(SCORED_FEATURES):
            raise ValueError(f"the plate scorer was fitted on {data.get('features')}, but reads {list(SCORED_FEATURES)}: refit it")
        info = {k: v for k, v in data.items() if k not in ("model", "threshold", "features")}
        return cls(Logistic.from_dict(data["model"]), float(data["threshold"]), info)

    def scores(self, features: np.ndarray) -> np.ndarray:
        """Scores of (n, len(CANDIDATE_FEATURES)) candidates."""
        rows = np.asarray(features, dtype=np.float64).reshape(-1, len(CANDIDATE_FEATURES))
        return self.model.probabilities(rows[:, _COLUMNS])[:, 1]

    def choose(self, candidates: Sequence[PlateCandidate]) -> Plate | None:
        """The plate for the prompt-free GrabCut to mask the food on
        (``realscale.segment.grabcut.PlateChoice``): the best scoring of a photo's candidates
        where its score clears the threshold (the plate that an estimate reports), else None.
        Where the widest candidate is seen from the side, it stays the plate: the scorer's own
        pick there is often a piece of it (docs/experiments.md#the-plate-under-a-bare-photos-food)."""
        widest = widest_plate(candidates)
        if widest is None or widest.seen_from_side:
            return widest
        scores = self.scores(np.array([c.features for c in candidates]))
        top = int(np.argmax(scores))
        return candidates[top].plate if scores[top] >= self.threshold else None


def _small_config(config: SegmentConfig) -> SegmentConfig:
    return replace(config, max_side=config.plate_max_side)


def _shrunk(mask: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    return cv2.resize(mask.astype(np.float32), (shape[1], shape[0]), interpolation=cv2.INTER_AREA) > 0.5


def label_candidates(
    ellipses: Sequence[np.ndarray], plate: np.ndarray | None, food: np.ndarray | None
) -> tuple[np.ndarray, np.ndarray]:
    """(is the true plate, is apart from it) of each candidate ellipse, against ``plate`` (its
    visible pixels) and ``food`` (the food's)."""
    if plate is None or not plate.any():
        return np.zeros(len(ellipses), dtype=bool), np.ones(len(ellipses), dtype=bool)
    food = np.zeros_like(plate) if food is None else food
    inside = np.array([(ellipse & plate).sum() for ellipse in ellipses], dtype=float)
    rest = np.array([(ellipse & ~food).sum() for ellipse in ellipses], dtype=float)
    matches = (inside >= MATCH_COVER * plate.sum()) & (inside >= MATCH_PURITY * np.maximum(rest, 1))
    return matches, inside < APART_COVER * plate.sum()


def plate_photo(
    photo_path: str, plate_mask: np.ndarray | None, food_mask: np.ndarray | None,
    config: SegmentConfig = DEFAULT_SEGMENT_CONFIG,
) -> PlatePhoto:
    """A training photo's candidates, labelled against its full-size plate and food masks."""
    small, _ = load_small(Path(photo_path), _small_config(config))
    candidates = plate_candidates(small, config)
    shape = small.shape[:2]
    plate = None if plate_mask is None else _shrunk(plate_mask, shape)
    food = None if food_mask is None else _shrunk(food_mask, shape)
    features = np.array([c.features for c in candidates]).reshape(-1, len(CANDIDATE_FEATURES))
    matches, apart = label_candidates([c.plate.ellipse for c in candidates], plate, food)
    return PlatePhoto(features, matches, apart, bool(plate is not None and plate.any()))


def fit_plate_scorer(photos: Sequence[PlatePhoto], l2: float = 0.01) -> PlateScorer:
    """Fit the candidate scorer and choose the reporting threshold.

    Positives are the candidates on a photo's true plate, negatives those apart from it (a plate
    with a wrong outline is neither); each photo's candidates weigh as much in total as another's,
    and the positives as much as the rest. The threshold is the lowest score (at least 0.5) that
    at most ``MAX_FALSE_SHARE`` of the photos reach with their best candidate apart from the
    plate: a photo less its plate stands for one without a plate.
    """
    usable = [p for p in photos if (p.matches | p.apart).any()]
    if not any(p.matches.any() for p in usable):
        raise ValueError("no training photo has a plate candidate on its plate: cannot fit a plate scorer")
    if not any(p.apart.any() for p in usable):
        raise ValueError("no training photo has a candidate apart from its plate: nothing to tell a plate from")
    keep = [p.matches | p.apart for p in usable]
    features = np.concatenate([p.features[k][:, _COLUMNS] for p, k in zip(usable, keep)])
    labels = [p.matches[k].astype(np.int64) for p, k in zip(usable, keep)]
    weights = photo_balanced_weights(labels)
    model = fit_logistic(features, np.concatenate(labels), ("other", "plate"), l2=l2, sample_weight=weights)
    scorer = PlateScorer(model, 0.5, {})
    false_best = np.array([top_score(scorer, p, p.apart)[0] for p in photos])
    threshold = float(max(0.5, np.quantile(false_best, 1.0 - MAX_FALSE_SHARE, method="higher") + 1e-6)) if len(photos) else 0.5
    with_plate = [p for p in photos if p.has_plate]
    found = [score >= threshold and on for score, on in (top_score(scorer, p) for p in with_plate)]
    info = {
        "photos": len(photos),
        "photos_with_plate": len(with_plate),
        "candidate_on_plate": int(sum(p.matches.any() for p in with_plate)),
        "train_found_share": float(np.mean(found)) if found else None,
        "train_false_share_apart_from_plate": float(np.mean(false_best >= threshold)) if len(photos) else None,
        "geometric_found_share": _geometric_found_share(with_plate),
    }
    return PlateScorer(model, threshold, info)


def _geometric_found_share(photos: Sequence[PlatePhoto]) -> float | None:
    """Share of the photos whose widest candidate (the unscored finder's pick) is the plate; the
    widest is approximated by the largest major_share, as the finder's rank is the width."""
    if not photos:
        return None
    major = CANDIDATE_FEATURES.index("major_share")
    return float(np.mean([bool(len(p.features)) and bool(p.matches[int(np.argmax(p.features[:, major]))]) for p in photos]))


@dataclass(frozen=True, eq=False)
class ScoredPlate:
    """The best scoring plate candidate of a photo (full-size ellipse mask), and its score."""

    ellipse: np.ndarray
    white: bool
    score: float
    reported: bool  # the score clears the scorer's threshold

    def to_dict(self) -> dict:
        return {"score": round(self.score, 4), "found": self.reported, "white": self.white}


def score_plate(photo_path: str, scorer: PlateScorer, config: SegmentConfig = DEFAULT_SEGMENT_CONFIG) -> ScoredPlate | None:
    """The photo's best scoring plate candidate; None where the finder proposes none."""
    small, full = load_small(Path(photo_path), _small_config(config))
    candidates = plate_candidates(small, config)
    if not candidates:
        return None
    scores = scorer.scores(np.array([c.features for c in candidates]))
    top = int(np.argmax(scores))
    plate: Plate = candidates[top].plate
    return ScoredPlate(upsample(plate.ellipse, full), plate.is_white(config), float(scores[top]), bool(scores[top] >= scorer.threshold))


def load_plate_scorer(path: str | None) -> PlateScorer | None:
    """The fitted scorer in ``path``; None where it was not fitted (its file says why)."""
    data = read_json(path, "plate scorer") if path else None
    if data is None or data.get("model") is None:
        return None
    try:
        return PlateScorer.from_dict(data)
    except (KeyError, ValueError) as exc:
        raise InputError(f"plate scorer {path} cannot be read: {exc}", path=path) from exc


def write_plate_mask(photo_png: str, out_png: str, scorer: PlateScorer | None) -> dict:
    """Write the plate of a user's photo as a mask of its fitted ellipse (all black where none is
    reported), and return what was found: ``found``, ``score`` and how (``scored``, or
    ``unscored`` where the run has no fitted scorer: the widest candidate, as before scoring)."""
    if scorer is None:
        plate = plate_in_photo(photo_png)
        ellipse, result = (None, {"found": False}) if plate is None else (plate[0], {"found": True, "white": plate[1]})
        result.update(score=None, how="unscored")
    else:
        scored = score_plate(photo_png, scorer)
        ellipse = scored.ellipse if scored is not None and scored.reported else None
        result = {"found": False, "score": None} if scored is None else scored.to_dict()
        result.update(how="scored", threshold=round(scorer.threshold, 4))
    if ellipse is None:
        height, width = load_image(photo_png, mode="L").shape
        ellipse = np.zeros((height, width), dtype=bool)
    save_image(out_png, ellipse.astype(np.uint8) * 255)
    return result
