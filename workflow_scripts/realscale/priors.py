"""Prior volumes that the prior-relative methods predict against, and the coin peer fits.

:class:`CategoryPriors`: the geometric mean of the training items' volumes per category
(``pairwise_prior``). :class:`ReferencePriors`: the coin-scaled food area to the power 1.5,
corrected per category and view (``coin_prior``, and ``pairwise_ref``'s prior). Both are fitted
on training data only and saved with a model. :func:`fitted_priors` fits a method's priors on a
study's training rows (out of fold for ``pairwise_ref``'s own training photos) and
:func:`prior_volumes` reads V_prior back from saved ones. Nothing here needs torch, so the
baseline and estimate jobs read it without it.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any, Mapping

import numpy as np
import pandas as pd

from .errors import InputError
from .io import cell_text
from .methods import PRIOR_METHODS
from .references import GEOM_CUE_NAMES
from .folds import stratified_folds
from .units import ML_PER_CUBIC_METRE

#: Folds of the training items for pairwise_ref's out-of-fold priors of the training photos.
PRIOR_FOLDS = 5


@dataclass(frozen=True)
class CategoryPriors:
    """Prior volume per category, mL: the geometric mean of the training items' gt volumes.

    ``fallback`` (the geometric mean over every training item) serves categories that
    no training item has. Built from training items only, and saved with the model, so
    a prediction never sees a test item's ground truth.
    """

    by_category: dict[str, float]
    fallback: float

    @classmethod
    def from_items(cls, categories, volumes_ml) -> CategoryPriors:
        """Priors from one (category, gt volume in mL) pair per training item."""
        categories = np.array([str(cat) for cat in np.asarray(categories, dtype=object).reshape(-1)])
        logs = np.log(np.asarray(volumes_ml, dtype=np.float64).reshape(-1))
        if categories.size == 0 or categories.size != logs.size:
            raise InputError(
                f"category priors need one volume per training item, got {logs.size} volumes "
                f"for {categories.size} items"
            )
        if not np.isfinite(logs).all():
            raise InputError("category priors need finite gt volumes > 0 for every training item")
        by_category = {
            cat: float(np.exp(logs[categories == cat].mean())) for cat in sorted(set(categories.tolist()))
        }
        return cls(by_category=by_category, fallback=float(np.exp(logs.mean())))

    def lookup(self, categories) -> np.ndarray:
        """V_prior (mL) for each category (the fallback for unseen ones), float64."""
        categories = np.asarray(categories, dtype=object).reshape(-1)
        return np.array([self.by_category.get(str(cat), self.fallback) for cat in categories], dtype=np.float64)

    def to_dict(self) -> dict[str, Any]:
        return {"by_category": dict(self.by_category), "fallback": float(self.fallback)}

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> CategoryPriors:
        return cls(
            by_category={str(k): float(v) for k, v in values["by_category"].items()},
            fallback=float(values["fallback"]),
        )


#: The category of no food in particular: its correction is that of all training photos of the view.
ANY_FOOD = ""
#: An estimate's ``reference_correction`` where its reference part took :data:`ANY_FOOD`'s: a guessed
#: category would set it off by the ratio of two foods' corrections
#: (docs/experiments.md#a-photos-view-from-its-plate).
ANY_FOOD_CORRECTION = "all foods"


@dataclass
class ReferencePriors:
    """Prior volume per photo from its reference object: c(category, view) x (food area in m^2)^1.5.

    The food area is the mask's area at the scale of the reference object the photo shows (a
    coin; the ``log_food_area_m2`` cue). The log correction c is the mean of log(V_gt / area^1.5)
    over the training photos of that category and view; where the category has no photo of that
    view, all foods' correction of the view plus the category's own offset from it (the mean,
    over its photos, of their log ratio less their view's correction over all foods: a two-way
    additive model of food and view); else that of the category over all views; else of all of
    that view, else of all (the ``coin_prior`` peer's formula). The view matters as much as the
    food: seen from above a food reads larger against its volume than from the side, by a factor
    2.2 over the embedded default's foods, so a category's mean over its few photos of other views
    is no stand-in for its top view (docs/experiments.md#a-missing-view-of-a-food). A category no
    training photo shows takes, before that last resort, the correction of its shape family
    (``family_of``: the synthfood generator that ``config/foods.csv`` names for it; a bread loaf
    is a bread slice's shape) in the same way: c is a shape factor, so a food of the same shape
    needs the same one. A photo without a reference object gets its category's prior
    (``categories``). Fitted on training photos only and saved with the model.
    """

    by_category_view: dict[str, float]  # "category|view" -> log correction
    by_category: dict[str, float]
    overall: float
    categories: CategoryPriors
    by_family_view: dict[str, float] = field(default_factory=dict)  # "family|view" -> log correction
    by_family: dict[str, float] = field(default_factory=dict)
    family_of: dict[str, str] = field(default_factory=dict)  # category -> shape family
    by_view: dict[str, float] = field(default_factory=dict)  # view -> log correction over all foods
    # category (family) -> mean of its photos' log ratio less their view's correction over all foods
    category_offset: dict[str, float] = field(default_factory=dict)
    family_offset: dict[str, float] = field(default_factory=dict)

    @classmethod
    def from_photos(
        cls, categories, views, metric_ml, gt_ml, items, family_of: Mapping[str, str] | None = None
    ) -> ReferencePriors:
        """Fit on training photos: ``metric_ml`` is area^1.5 in mL (NaN without a reference);
        ``family_of`` maps categories to shape families (:func:`realscale.foods.shape_families`)."""
        family_of = {str(k): str(v) for k, v in (family_of or {}).items()}
        frame = pd.DataFrame(
            {
                "category": np.asarray(categories).astype(str),
                "view": np.asarray(views).astype(str),
                "metric": np.asarray(metric_ml, dtype=float),
                "gt": np.asarray(gt_ml, dtype=float),
                "item": np.asarray(items).astype(str),
            }
        )
        per_item = frame.drop_duplicates("item")
        priors = CategoryPriors.from_items(per_item["category"], per_item["gt"])
        seen = frame[np.isfinite(frame["metric"]) & (frame["metric"] > 0)]
        if seen.empty:
            return cls({}, {}, 0.0, priors, family_of=family_of)
        log_ratio = np.log(seen["gt"] / seen["metric"])
        family = seen["category"].map(family_of)
        by_view = _mean_by(log_ratio, seen["view"])
        off_view = log_ratio - seen["view"].map(by_view)  # each photo against all foods of its view
        return cls(
            by_category_view=_mean_by(log_ratio, seen["category"], seen["view"]),
            by_category=_mean_by(log_ratio, seen["category"]),
            overall=float(np.mean(log_ratio.to_numpy())),
            categories=priors,
            by_family_view=_mean_by(log_ratio, family, seen["view"]),
            by_family=_mean_by(log_ratio, family),
            family_of=family_of,
            by_view=by_view,
            category_offset=_mean_by(off_view, seen["category"]),
            family_offset=_mean_by(off_view, family),
        )

    def log_corrections(self, categories, views) -> np.ndarray:
        """log c per photo: of its category and view, else all foods' of its view plus the
        category's offset, else of its category; for a category no training photo shows, of its
        family in the same way; else of all photos of its view, else of all photos.
        :data:`ANY_FOOD` takes the correction of all foods."""
        pairs = zip(np.asarray(categories).astype(str), np.asarray(views).astype(str))
        return np.array([self._correction(cat, view)[0] for cat, view in pairs], dtype=np.float64)

    def correction_source(self, category: str) -> str:
        """Whose correction a photo of ``category`` gets: "category", "family <name>" or "overall"."""
        return self._correction(category, "")[1]

    def _correction(self, category: str, view: str) -> tuple[float, str]:
        """(log c, its source): the category's, else (unseen) its family's, each by view first."""
        family = self.family_of.get(category)
        levels = [(category, self.by_category_view, self.category_offset, self.by_category, "category")]
        if family is not None:
            levels.append((family, self.by_family_view, self.family_offset, self.by_family, f"family {family}"))
        for key, by_view, offset, by_key, source in levels:
            if f"{key}|{view}" in by_view:
                return by_view[f"{key}|{view}"], source
            if view in self.by_view and key in offset:  # the view over all foods, and the food's offset
                return self.by_view[view] + offset[key], source
            if key in by_key:
                return by_key[key], source
        if view in self.by_view:
            return self.by_view[view], "overall"
        return self.overall, "overall"

    def lookup(self, categories, views, metric_ml) -> np.ndarray:
        """V_prior (mL) per photo, float64."""
        categories = np.asarray(categories).astype(str)
        metric = np.asarray(metric_ml, dtype=float)
        out = self.categories.lookup(categories)
        seen = np.isfinite(metric) & (metric > 0)
        if seen.any() and (self.by_category_view or self.by_category):
            out[seen] = metric[seen] * np.exp(self.log_corrections(categories[seen], np.asarray(views)[seen]))
        return out

    def to_dict(self) -> dict[str, Any]:
        return {
            "kind": "reference",
            "by_category_view": dict(self.by_category_view),
            "by_category": dict(self.by_category),
            "overall": float(self.overall),
            "categories": self.categories.to_dict(),
            "by_family_view": dict(self.by_family_view),
            "by_family": dict(self.by_family),
            "family_of": dict(self.family_of),
            "by_view": dict(self.by_view),
            "category_offset": dict(self.category_offset),
            "family_offset": dict(self.family_offset),
        }

    @classmethod
    def from_dict(cls, values: dict[str, Any]) -> ReferencePriors:
        return cls(
            by_category_view={str(k): float(v) for k, v in values["by_category_view"].items()},
            by_category={str(k): float(v) for k, v in values["by_category"].items()},
            overall=float(values["overall"]),
            categories=CategoryPriors.from_dict(values["categories"]),
            # Fits saved before shape families have none: their unseen categories take the overall.
            by_family_view={str(k): float(v) for k, v in values.get("by_family_view", {}).items()},
            by_family={str(k): float(v) for k, v in values.get("by_family", {}).items()},
            family_of={str(k): str(v) for k, v in values.get("family_of", {}).items()},
            # and fits saved before views over all foods take the overall for every view
            by_view={str(k): float(v) for k, v in values.get("by_view", {}).items()},
            # and fits saved before the offsets take a category's mean over all views for a missing view
            category_offset={str(k): float(v) for k, v in values.get("category_offset", {}).items()},
            family_offset={str(k): float(v) for k, v in values.get("family_offset", {}).items()},
        )


def _mean_by(values: pd.Series, *keys: pd.Series) -> dict[str, float]:
    """Mean of ``values`` per key (the keys' values joined by "|"); rows missing a key are left out."""
    known = np.logical_and.reduce([key.notna().to_numpy() for key in keys])
    joined = ["|".join(map(str, parts)) for parts in zip(*(key[known] for key in keys))]
    return {str(k): float(x) for k, x in values[known].groupby(joined).mean().items()}


def priors_from_dict(values: dict[str, Any]) -> CategoryPriors | ReferencePriors:
    """The saved priors of a checkpoint: reference priors where marked so, else category priors."""
    return ReferencePriors.from_dict(values) if values.get("kind") == "reference" else CategoryPriors.from_dict(values)


# --------------------------------------------------------------------------- priors of a study's photos


def fitted_priors(photos: pd.DataFrame, method: str, geom: np.ndarray | None, seed: int):
    """A prior-relative method's priors fitted on the ``split == "train"`` rows and V_prior per
    row (NaN without training rows); (None, None) for the other methods."""
    if method not in PRIOR_METHODS:
        return None, None
    if method == "pairwise_ref":
        return reference_priors(photos, reference_metric_ml(geom), seed)
    priors = training_priors(photos)
    return priors, priors.lookup(photos.category) if priors is not None else np.full(len(photos), np.nan)


def training_priors(photos: pd.DataFrame) -> CategoryPriors | None:
    """Category priors (mL) from the ``split == "train"`` rows, one gt volume per item; None without any.

    Per category the geometric mean of its training items' gt volumes, and that of all training
    items as the fallback.
    """
    train = photos[photos.split == "train"].drop_duplicates("item_id")
    if train.empty:
        return None
    return CategoryPriors.from_items(train.category.astype(str), train.gt_volume_ml.to_numpy(dtype=float))


def reference_metric_ml(geom: np.ndarray) -> np.ndarray:
    """(food area in m^2, at the reference object's scale)^1.5 in mL per photo, from its cues;
    NaN where the photo shows no reference object."""
    geom = np.asarray(geom, dtype=np.float64)
    shows = geom[:, GEOM_CUE_NAMES.index("has_ref")] > 0.5
    log_area = geom[:, GEOM_CUE_NAMES.index("log_food_area_m2")]
    return np.where(shows, np.exp(1.5 * log_area) * ML_PER_CUBIC_METRE, np.nan)


def _views(photos: pd.DataFrame) -> np.ndarray:
    return photos.view.map(cell_text).to_numpy() if "view" in photos else np.full(len(photos), "")


def reference_priors(photos: pd.DataFrame, metric_ml: np.ndarray, seed: int):
    """pairwise_ref's priors fitted on the ``split == "train"`` rows, and V_prior per row.

    A training photo's V_prior is out of fold (fitted without the items of its fold, as a test
    photo's never sees its own volume): in-fold, the prior would already hold the answer and the
    network would learn to trust it more than it deserves. Other rows get the full fit, which is
    the one saved with the model. Returns (None, NaN) without training rows.
    """
    train = (photos.split == "train").to_numpy()
    if not train.any():
        return None, np.full(len(photos), np.nan)
    views, metric = _views(photos), np.asarray(metric_ml, dtype=float)

    def fit(rows: np.ndarray) -> ReferencePriors:
        return ReferencePriors.from_photos(
            photos.category[rows], views[rows], metric[rows], photos.gt_volume_ml[rows], photos.item_id[rows]
        )

    full = fit(train)
    prior = full.lookup(photos.category, views, metric)
    fold_of = stratified_folds(photos.item_id[train].astype(str), photos.category[train].astype(str), PRIOR_FOLDS, seed, salt="prior")
    fold = photos.item_id.astype(str).map(fold_of).to_numpy()
    for k in range(PRIOR_FOLDS):
        held = train & (fold == k)
        if held.any() and (train & ~held).any():
            prior[held] = fit(train & ~held).lookup(photos.category, views, metric)[held]
    return full, prior


def prior_volumes(priors, photos: pd.DataFrame, geom: np.ndarray | None) -> np.ndarray:
    """V_prior (mL) of every row of ``photos`` from fitted priors (a model's, at prediction)."""
    if isinstance(priors, ReferencePriors):
        return priors.lookup(photos.category, _views(photos), reference_metric_ml(geom))
    return priors.lookup(photos.category.astype(str))
