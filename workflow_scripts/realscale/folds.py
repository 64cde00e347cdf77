"""How items are split, in one place: the train/test split of a dataset, the cross-validation
folds of the training items (shared by every method's CV, learned or not), the validation
hold-out that early stopping watches, and the out-of-fold priors' folds.

Every split draws the same way (:func:`ranked_by_category`): a category's items ranked by a
hash of (seed, salt, item id), the first of them held out. A split's counts say how many.

Kept free of torch: the baseline CV job reads it without loading the Real-Scale Module.
"""

from __future__ import annotations

from typing import Callable, Sequence

import numpy as np
import pandas as pd

from .errors import ConfigError, InputError
from .seeding import stable_seed


def items_by_category(item_ids: Sequence[str], categories: Sequence[str]) -> dict[str, list[str]]:
    """Category -> its distinct items, in the order first seen (one entry per photo row is fine).
    An item under two categories is refused: stratifying would deal it twice."""
    if len(item_ids) != len(categories):
        raise ValueError("item_ids and categories differ in length")
    category_of: dict[str, str] = {}
    by_category: dict[str, list[str]] = {}
    for item, category in zip(map(str, item_ids), map(str, categories)):
        seen = category_of.get(item)
        if seen is None:
            category_of[item] = category
            by_category.setdefault(category, []).append(item)
        elif seen != category:
            raise InputError(f"item {item!r} has photos in more than one category", item=item)
    return by_category


def ranked_by_category(item_ids: Sequence[str], categories: Sequence[str], seed: int, salt: str) -> dict[str, list[str]]:
    """Category -> its distinct items ranked by a hash of (seed, salt, item id): the draw that
    every split of items makes, so that none depends on the order of the rows and adding an item
    moves only the items ranked after it."""
    return {
        category: sorted(members, key=lambda item: (stable_seed(seed, salt, item), item))
        for category, members in items_by_category(item_ids, categories).items()
    }


def stratified_folds(item_ids: Sequence[str], categories: Sequence[str], folds: int, seed: int, salt: str = "cv") -> dict[str, int]:
    """Item -> fold in [0, folds) (one entry per item or per photo), stratified by category: a
    category's items are dealt to consecutive folds, so one with n items lies in min(n, folds)
    folds and is never wholly held out unless it has a single item. The deal runs on across
    categories, so fold sizes differ by at most one. A plain permutation of 75 ECUSTFD items
    held out 2-5 whole categories a draw, whose category prior then fell back to the global
    mean, and moved the CV figure by 5.5 points between draws (docs/experiments.md, "Stratified folds").
    """
    by_category = ranked_by_category(item_ids, categories, seed, f"{salt}-fold")
    order = sorted(by_category, key=lambda category: (stable_seed(seed, f"{salt}-category", category), category))
    fold_of, dealt = {}, 0
    for category in order:
        for item in by_category[category]:
            fold_of[item] = dealt % folds
            dealt += 1
    return fold_of


def training_item_folds(photos: pd.DataFrame, folds: int, seed: int) -> np.ndarray:
    """Each photo row's CV fold (float, NaN off the ``split == "train"`` rows): the training items
    dealt by :func:`stratified_folds`, each item's photos in its fold."""
    is_train = (photos.split.astype(str) == "train").to_numpy()
    item_ids = photos.item_id.astype(str)
    n_items = item_ids[is_train].nunique()
    if int(folds) != folds or not 2 <= folds <= n_items:
        raise ConfigError(f"cross_validate.folds: must be an integer from 2 to the {n_items} training items, got {folds!r}")
    fold_of = stratified_folds(item_ids[is_train], photos.category[is_train], int(folds), seed)
    return item_ids.map(fold_of).where(is_train).to_numpy(dtype=float)


def held_out_items(ranked: dict[str, list[str]], counts: dict[str, int]) -> set[str]:
    """The first ``counts[category]`` items of each category's ranking (:func:`ranked_by_category`)."""
    return {item for category, members in ranked.items() for item in members[: counts.get(category, 0)]}


def split_by_counts(
    item_ids: Sequence[str], categories: Sequence[str], seed: int, counts_of: Callable[[dict[str, int]], dict[str, int]]
) -> list[str]:
    """"test" or "train" per entry of ``item_ids``: each category's first ranked items held out,
    as many as ``counts_of`` (category -> its item count) gives it."""
    ranked = ranked_by_category(item_ids, categories, seed, "split")
    test = held_out_items(ranked, counts_of({category: len(members) for category, members in ranked.items()}))
    return ["test" if str(item) in test else "train" for item in item_ids]


def proportional_counts(sizes: dict[str, int], total: int, seed: int, at_least_one: bool) -> dict[str, int]:
    """``total`` held-out items shared among categories of ``sizes`` items, by largest remainder
    of ``total`` x their share; every category keeps one item in. ``at_least_one`` gives each
    category of two or more items one held out first (as far as ``total`` allows). Ties in the
    remainders are broken by a seeded hash, so no category is favoured by its name."""
    n_items = sum(sizes.values())
    quota = {cat: total * size / n_items for cat, size in sizes.items()}
    floor = 1 if at_least_one else 0
    counts = {cat: min(max(int(np.floor(quota[cat])), floor if sizes[cat] >= 2 else 0), max(sizes[cat] - 1, 0)) for cat in sizes}
    order = sorted(sizes, key=lambda cat: (-(quota[cat] - np.floor(quota[cat])), stable_seed(seed, "share-tie", cat), cat))
    while sum(counts.values()) < total:
        grown = [cat for cat in order if counts[cat] < sizes[cat] - 1][: total - sum(counts.values())]
        if not grown:
            break
        for cat in grown:
            counts[cat] += 1
    while sum(counts.values()) > total:
        cat = max(counts, key=lambda c: (counts[c] - quota[c], stable_seed(seed, "share-tie", c), c))
        counts[cat] -= 1
    return counts


def split_validation(photos: pd.DataFrame, fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Hold out about ``fraction`` of the items of ``photos``, stratified by category.

    Every photo of an item goes to the same side. round(fraction x items) items are held out
    in all, shared among the categories by :func:`proportional_counts`, and every category keeps
    at least one training item. Returns (train, val) positional row indices into ``photos``,
    each ascending.
    """
    if not 0 <= fraction < 1:
        raise ConfigError(f"val_fraction: must be in [0, 1), got {fraction}")
    ranked = ranked_by_category(photos.item_id, photos.category, seed, "validation")
    sizes = {cat: len(members) for cat, members in ranked.items()}
    counts = proportional_counts(sizes, int(np.floor(fraction * sum(sizes.values()) + 0.5)), seed, at_least_one=False)
    is_val = photos.item_id.astype(str).isin(held_out_items(ranked, counts)).to_numpy()
    return np.flatnonzero(~is_val), np.flatnonzero(is_val)
