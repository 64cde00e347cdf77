"""Recognising the food: a linear probe on the frozen encoder's embedding of the photo, or on
the look of the food's mask (its colours and outline, :func:`look_features`).

The probe is a multinomial logistic model over the training photos' categories. It answers
top-k categories with probabilities, and "unknown" when even the best is too unlikely. The
threshold keeps ``KEEP_KNOWN`` of the right held-out guesses of known foods; how many photos
of a food the probe never saw (each category held out in turn) it then catches is recorded.
Its held-out folds are the item folds of :func:`realscale.folds.stratified_folds`.

A probe fitted on synthfood's renders recognises real foods better by their look than by the
encoder's embedding (docs/experiments.md#a-foods-category-by-its-look).
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np

from ..folds import stratified_folds
from .logistic import Logistic, fit_logistic

#: Folds of the items for the held-out probabilities that set the threshold.
FOLDS = 5
TOP_K = 3
#: Share of the right held-out guesses that the "unknown" threshold keeps.
KEEP_KNOWN = 0.95
#: What the probe reads (find.category_features): the encoder's photo feature, or the mask's look.
FEATURE_KINDS = ("encoder", "look")
#: Hue bins of the look's colour histogram (weighted by chroma).
HUE_BINS = 12
LOOK_DIM = HUE_BINS + 13


@dataclass(frozen=True)
class CategoryProbe:
    model: Logistic
    min_probability: float  # below it, the answer is "unknown"
    info: dict
    features: str = "encoder"  # one of FEATURE_KINDS

    def to_dict(self) -> dict:
        return {"model": self.model.to_dict(), "min_probability": self.min_probability, "features": self.features, **self.info}

    @classmethod
    def from_dict(cls, data: dict) -> "CategoryProbe":
        info = {k: v for k, v in data.items() if k not in ("model", "min_probability", "features")}
        features = str(data.get("features", "encoder"))
        if features not in FEATURE_KINDS:
            raise ValueError(f"category probe features {features!r} is none of {FEATURE_KINDS}")
        return cls(Logistic.from_dict(data["model"]), float(data["min_probability"]), info, features)

    def guess(self, feature: np.ndarray, k: int = TOP_K) -> dict:
        """``{"category": best or "", "probability": p, "top": [{category, probability}...]}``."""
        probabilities = self.model.probabilities(np.asarray(feature, dtype=np.float64).reshape(1, -1))[0]
        order = np.argsort(-probabilities, kind="stable")[:k]
        top = [{"category": self.model.classes[i], "probability": round(float(probabilities[i]), 4)} for i in order]
        best = top[0]
        known = best["probability"] >= self.min_probability
        return {"category": best["category"] if known else "", "probability": best["probability"], "top": top}


def look_features(photo: np.ndarray, mask: np.ndarray) -> np.ndarray | None:
    """(LOOK_DIM,) the look of the food under ``mask`` in ``photo`` (RGB uint8), or None for a
    mask of fewer than 20 pixels: a chroma-weighted hue histogram; the lightness, a and b of Lab
    (means, their spread, and against the rest of the photo's median, which takes out the white
    balance); the chroma's mean and 90th percentile; the outline's elongation (log) and solidity."""
    inside = np.asarray(mask, dtype=bool)
    if inside.sum() < 20:
        return None
    lab = cv2.cvtColor(np.asarray(photo[..., :3], dtype=np.float32) / 255.0, cv2.COLOR_RGB2Lab)
    lightness, a, b = (lab[..., k][inside] for k in range(3))
    rest = lab[~inside] if (~inside).any() else lab.reshape(-1, 3)
    rest_l, rest_a, rest_b = np.median(rest, axis=0)
    chroma, hue = np.hypot(a, b), np.arctan2(b, a)
    histogram = np.histogram(hue, bins=HUE_BINS, range=(-np.pi, np.pi), weights=chroma)[0]
    histogram = histogram / max(histogram.sum(), 1e-6)
    contours, _ = cv2.findContours(inside.astype(np.uint8), cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_SIMPLE)
    outline = max(contours, key=cv2.contourArea)
    width, height = cv2.minAreaRect(outline)[1]
    hull = cv2.contourArea(cv2.convexHull(outline))
    return np.concatenate([histogram, [
        lightness.mean() / 100, lightness.std() / 100, (lightness.mean() - rest_l) / 100,
        a.mean() / 50, b.mean() / 50, (a.mean() - rest_a) / 50, (b.mean() - rest_b) / 50,
        a.std() / 50, b.std() / 50, chroma.mean() / 50, np.percentile(chroma, 90) / 50,
        np.log(max(width, height) / max(min(width, height), 1.0)), cv2.contourArea(outline) / max(hull, 1.0),
    ]])


def _fold_of(items: np.ndarray, categories: np.ndarray) -> np.ndarray:
    """Each photo's fold, by its item (all photos of an item in one fold), stratified by category."""
    fold = stratified_folds(items.astype(str), categories.astype(str), min(FOLDS, len(set(items))), seed=0, salt="category-probe")
    return np.array([fold[str(item)] for item in items])


def _fit(features: np.ndarray, categories: np.ndarray, l2: float) -> Logistic:
    classes = tuple(sorted(set(categories)))
    index = {c: i for i, c in enumerate(classes)}
    labels = np.array([index[c] for c in categories])
    # every category weighs the same, however many photos it has
    counts = np.bincount(labels, minlength=len(classes))
    return fit_logistic(features, labels, classes, l2=l2, sample_weight=1.0 / counts[labels])


def fit_category_probe(
    features: np.ndarray, categories: Sequence[str], items: Sequence[str], l2: float = 0.01, kind: str = "encoder"
) -> CategoryProbe:
    """Fit the probe on (n, d) photo ``features`` and set its "unknown" threshold.

    Held-out probabilities come from folds of the items (known foods) and from refits with one
    category left out (unknown foods, for the record of how many the threshold catches).
    """
    x = np.asarray(features, dtype=np.float64)
    cats = np.asarray(categories, dtype=object)
    folds = _fold_of(np.asarray(items, dtype=object), cats)
    known_best, known_right = np.zeros(len(x)), np.zeros(len(x), dtype=bool)
    for k in range(FOLDS):
        held = folds == k
        if not held.any() or len(set(cats[~held])) < 2:
            continue
        model = _fit(x[~held], cats[~held], l2)
        p = model.probabilities(x[held])
        known_best[held] = p.max(axis=1)
        known_right[held] = np.array(model.classes)[p.argmax(axis=1)] == cats[held]
    unknown_best = []
    if len(set(cats)) > 2:
        for category in sorted(set(cats)):
            out = cats == category
            unknown_best.append(_fit(x[~out], cats[~out], l2).probabilities(x[out]).max(axis=1))
    unknown = np.concatenate(unknown_best) if unknown_best else np.zeros(0)
    kept = known_best[known_right]
    threshold = float(np.quantile(kept, 1.0 - KEEP_KNOWN)) if len(kept) else 0.0
    info = {
        "photos": int(len(x)),
        "categories": sorted(set(cats)),
        "heldout_top1": float(known_right.mean()),
        "heldout_known_kept": float(np.mean(known_best[known_right] >= threshold)) if known_right.any() else None,
        "heldout_unknown_caught": float(np.mean(unknown < threshold)) if len(unknown) else None,
    }
    return CategoryProbe(_fit(x, cats, l2), threshold, info, kind)
