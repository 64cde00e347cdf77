"""A prompt-free food segmenter: a logistic decoder on a frozen encoder's feature maps, refined
by GrabCut.

Each stride-16 cell of the photo is scored as food or not by a logistic model over the cell's
features (:class:`..embed.FeatureMaps`), fitted on the training photos' masks (synthfood's exact
ones; a real dataset's box-prompted GrabCut masks). The score map, upsampled to the photo,
seeds GrabCut: sure food above ``SURE_FOOD``, sure background below ``SURE_BACKGROUND``, and
probable either way around 0.5. The largest component is the food, and the mean score inside it
is the mask's score.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable, Sequence

import cv2
import numpy as np

from .logistic import Logistic, fit_logistic

Maps = Callable[[np.ndarray], np.ndarray]  # RGB photo -> (rows, cols, d) features
#: Cells sampled per training photo (the maps hold a few hundred each).
CELLS_PER_PHOTO = 150
SURE_FOOD = 0.9
SURE_BACKGROUND = 0.05
GRABCUT_ITERATIONS = 4


@dataclass(frozen=True)
class FoodSegmenter:
    model: Logistic
    info: dict

    def to_dict(self) -> dict:
        return {"model": self.model.to_dict(), **self.info}

    @classmethod
    def from_dict(cls, data: dict) -> "FoodSegmenter":
        return cls(Logistic.from_dict(data["model"]), {k: v for k, v in data.items() if k != "model"})

    def score_map(self, features: np.ndarray) -> np.ndarray:
        rows, cols, depth = features.shape
        return self.model.probabilities(features.reshape(-1, depth))[:, 1].reshape(rows, cols)


def cell_labels(mask: np.ndarray, shape: tuple[int, int]) -> np.ndarray:
    """Food (1) where over half of a cell of ``shape`` (rows, cols) is food in ``mask``."""
    share = cv2.resize(mask.astype(np.float32), (shape[1], shape[0]), interpolation=cv2.INTER_AREA)
    return (share > 0.5).astype(np.int64)


def fit_food_segmenter(
    photos: Sequence[np.ndarray], masks: Sequence[np.ndarray], maps: Maps, l2: float = 0.01, seed: int = 0
) -> FoodSegmenter:
    """Fit the cell scorer on training ``photos`` and their bool ``masks``; food and background
    cells weigh the same in total."""
    rng = np.random.default_rng(seed)
    rows, labels = [], []
    for photo, mask in zip(photos, masks):
        features = maps(photo)
        grid = features.shape[:2]
        pick = rng.choice(grid[0] * grid[1], size=min(CELLS_PER_PHOTO, grid[0] * grid[1]), replace=False)
        rows.append(features.reshape(-1, features.shape[2])[pick])
        labels.append(cell_labels(mask, grid).reshape(-1)[pick])
    x, y = np.concatenate(rows), np.concatenate(labels)
    if y.min() == y.max():
        raise ValueError("the training masks give cells of one kind only: cannot fit a food segmenter")
    share = y.mean()
    weights = np.where(y == 1, 0.5 / share, 0.5 / (1.0 - share))
    model = fit_logistic(x, y, ("background", "food"), l2=l2, sample_weight=weights)
    return FoodSegmenter(model, {"photos": len(photos), "cells": int(len(y)), "food_cell_share": float(share)})


def _largest(mask: np.ndarray) -> np.ndarray:
    count, labels, stats, _ = cv2.connectedComponentsWithStats(mask.astype(np.uint8), connectivity=8)
    if count <= 1:
        return np.zeros(mask.shape, dtype=bool)
    return labels == 1 + int(np.argmax(stats[1:, cv2.CC_STAT_AREA]))


def segment_food(photo: np.ndarray, segmenter: FoodSegmenter, maps: Maps) -> tuple[np.ndarray, float]:
    """(bool food mask at the photo's size, its score: the mean cell score inside it)."""
    height, width = photo.shape[:2]
    scores = cv2.resize(segmenter.score_map(maps(photo)).astype(np.float32), (width, height), interpolation=cv2.INTER_LINEAR)
    seeds = np.full((height, width), cv2.GC_PR_BGD, np.uint8)
    seeds[scores > 0.5] = cv2.GC_PR_FGD
    seeds[scores > SURE_FOOD] = cv2.GC_FGD
    seeds[scores < SURE_BACKGROUND] = cv2.GC_BGD
    mask = scores > 0.5
    some_food = ((seeds == cv2.GC_FGD) | (seeds == cv2.GC_PR_FGD)).any()
    if some_food and ((seeds == cv2.GC_BGD) | (seeds == cv2.GC_PR_BGD)).any():  # GrabCut needs both
        background, foreground = np.zeros((1, 65)), np.zeros((1, 65))
        cv2.grabCut(np.ascontiguousarray(photo[..., :3]), seeds, None, background, foreground, GRABCUT_ITERATIONS, cv2.GC_INIT_WITH_MASK)
        mask = (seeds == cv2.GC_FGD) | (seeds == cv2.GC_PR_FGD)
    mask = _largest(mask)
    score = float(scores[mask].mean()) if mask.any() else 0.0
    return mask, score
