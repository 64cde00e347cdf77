"""Cross-validation folds of the training items, shared by every method's CV (learned or not).

Kept free of torch: the baseline CV job reads it without loading the Real-Scale Module.
"""

from __future__ import annotations

from typing import Sequence

import numpy as np
import pandas as pd

from .errors import ConfigError
from .seeding import stable_seed


def stratified_folds(item_ids: Sequence[str], categories: Sequence[str], folds: int, seed: int) -> dict[str, int]:
    """Item -> fold in [0, folds), stratified by category: a category's items are dealt to
    consecutive folds, so one with n items lies in min(n, folds) folds and is never wholly held
    out unless it has a single item. The deal runs on across categories, so fold sizes differ
    by at most one. A plain permutation of 75 ECUSTFD items held out 2-5 whole categories a draw,
    whose category prior then fell back to the global mean, and moved the CV figure by 5.5 points
    between draws (docs/datasets.md, "ECUSTFD").
    """
    if len(item_ids) != len(categories):
        raise ValueError("item_ids and categories differ in length")
    by_category: dict[str, list[str]] = {}
    for item, category in zip(item_ids, categories):
        by_category.setdefault(str(category), []).append(str(item))
    order = sorted(by_category, key=lambda category: (stable_seed(seed, "cv-category", category), category))
    fold_of, dealt = {}, 0
    for category in order:
        members = sorted(by_category[category], key=lambda item: (stable_seed(seed, "cv-fold", item), item))
        for item in members:
            fold_of[item] = dealt % folds
            dealt += 1
    return fold_of


def training_item_folds(photos: pd.DataFrame, folds: int, seed: int) -> np.ndarray:
    """Each photo row's CV fold (float, NaN off the ``split == "train"`` rows): the training items
    dealt by :func:`stratified_folds`, each item's photos in its fold."""
    is_train = (photos.split.astype(str) == "train").to_numpy()
    item_ids = photos.item_id.astype(str)
    item_category = photos[is_train].groupby(item_ids[is_train]).category.first().astype(str)
    if int(folds) != folds or not 2 <= folds <= len(item_category):
        raise ConfigError(
            f"cross_validate.folds: must be an integer from 2 to the {len(item_category)} training items, got {folds!r}"
        )
    fold_of = stratified_folds(item_category.index, item_category.to_numpy(), int(folds), seed)
    return item_ids.map(fold_of).where(is_train).to_numpy(dtype=float)
