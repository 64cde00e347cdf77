"""The food segmenter: a logistic model that scores each cell of a frozen encoder's feature maps
as food or not.

Each stride-16 cell of the photo is scored over its features (:class:`..embed.FeatureMaps`),
fitted on the training photos' masks (synthfood's exact ones; a real dataset's box-prompted
GrabCut masks). :mod:`.food_box` finds the food's box on the score map.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np

from .logistic import Logistic, fit_logistic

#: Cells sampled per training photo (the maps hold a few hundred each).
CELLS_PER_PHOTO = 150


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
    feature_maps: Sequence[np.ndarray], masks: Sequence[np.ndarray], l2: float = 0.01, seed: int = 0
) -> FoodSegmenter:
    """Fit the cell scorer on training photos' (rows, cols, d) ``feature_maps`` and their bool
    ``masks``; food and background cells weigh the same in total."""
    rng = np.random.default_rng(seed)
    rows, labels = [], []
    for features, mask in zip(feature_maps, masks):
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
    return FoodSegmenter(model, {"photos": len(feature_maps), "cells": int(len(y)), "food_cell_share": float(share)})
