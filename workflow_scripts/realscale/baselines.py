"""The non-learned baselines, each a function from the sheets to the predictions table.

* ``dataset_mean`` / ``category_mean``: the paper's trivial baselines (mean training volume).
* ``plate_prior``: reference-object scaling as users do it today (CrossRecon, MonoBite,
  food_volume_estimation): the plate's apparent major axis gives metres per pixel, which scales
  the silhouette reconstruction to mL, times a per-category correction fitted on training items.
  ``plate_prior_nominal`` assumes one plate diameter (what a user knows); ``plate_prior_true``
  uses each photo's true diameter and is an upper bound.
* ``typical_portion``: the middle of the category's size range in the foods table, which is
  what a dietitian without the tool writes down.
* ``coin_prior``: a reference object of known size (the coin beside the food) gives metres
  per pixel at the table; the food mask's area in m² gives a volume scale (A^1.5), times a
  per-category-and-view correction fitted on training photos.
* ``coin_ridge``: a ridge regression of log V on the coin-scaled mask area and box sides per
  view, plus category and view, with the penalty chosen by item-wise cross-validation.
* ``coin_two_view``: the same ridge, per item, on the coin-scaled extent of its top photo and
  of its side photo together (area from above, height from the side); it needs both photos.
* ``coin_fill``: the same two photos' area times height, times the fill of the food's shape
  (:mod:`realscale.fill`): one fitted factor where the ridge fits seven weights.
Every function returns the predictions-CSV columns (``evaluate.PREDICTION_COLUMNS``);
:func:`run_baseline` runs one by name, as the baseline job does.
"""

from __future__ import annotations

import math
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass, field
from typing import ClassVar

import numpy as np
import pandas as pd

from .dataset import item_frame_of, load_sheets, primary_frame
from .errors import ConfigError, InputError
from .evaluate import PREDICTION_COLUMNS, write_predictions
from .extents import REFERENCE_FEATURES, reference_scaled_extents, two_view_table, view_of
from .fill import FillFit, fill_factors, fit_fill
from .foods import FoodSpec, load_foods, shape_families
from .io import cell_text, load_image, read_json, write_json
from .folds import stratified_folds, training_item_folds
from .methods import BASELINE_METHODS, COIN_METHODS, PLATE_METHODS
from .priors import ReferencePriors
from .references import fit_ellipse_major_axis_px, load_references
from .units import ML_PER_CUBIC_METRE

PLATE_PRIOR_VARIANTS: tuple[str, ...] = ("nominal", "true")


class NothingToFit(InputError):
    """A reference baseline's training photos show none of its reference objects."""


@dataclass(frozen=True)
class PlatePriorConfig:
    """Settings of the reference-object (plate) baseline."""

    correction: str = "geometric_mean"  # or "median": how V_gt / V_metric is pooled per category
    nominal_diameter_m: float | None = None  # None: median plate diameter of the training frames
    min_category_frames: int = 1  # fewer training frames than this fall back to the global factor
    max_mask_side: int | None = None  # downsize plate masks on load (pixel units are rescaled back)


# --------------------------------------------------------------------------- shared helpers


def choose_headline_frames(frames: pd.DataFrame, seed: int = 0) -> pd.Series:
    """Boolean Series marking each item's primary frame (:func:`dataset.primary_frame`).

    The same seeded frame the learned methods report as headline; independent of row order.
    """
    flags = pd.Series(False, index=frames.index)
    item_ids = frames["item_id"].astype(str)
    frame_ids = frames["frame_id"].astype(str)
    for item_id, group in frame_ids.groupby(item_ids, sort=True):
        primary = primary_frame(item_id, sorted(set(group)), seed)
        flags.at[group.index[group.to_numpy() == primary][0]] = True
    return flags


def _headline_flags(frames: pd.DataFrame, seed: int) -> pd.Series:
    if "headline" in frames.columns:
        return frames["headline"].astype(str).str.strip().str.lower().isin(["true", "1", "1.0"])
    return choose_headline_frames(frames, seed)


def _items_by_id(items: pd.DataFrame) -> pd.DataFrame:
    for col in ("item_id", "category", "split", "gt_volume_ml"):
        if col not in items.columns:
            raise InputError(f"items sheet lacks column {col!r}")
    items = items.copy()
    items["item_id"] = items["item_id"].astype(str)
    return items.drop_duplicates("item_id").set_index("item_id", drop=False)


def _prediction_frame(
    frames: pd.DataFrame, items: pd.DataFrame, v_est_ml, seed: int, v_hat=np.nan, v_recon=np.nan
) -> pd.DataFrame:
    item_ids = frames["item_id"].astype(str)
    unknown = sorted(set(item_ids) - set(items.index))
    if unknown:
        raise InputError(
            f"frames name items missing from the items sheet: {unknown[:5]}", item=unknown[0]
        )
    out = pd.DataFrame(
        {
            "item_id": item_ids.to_numpy(),
            "frame_id": frames["frame_id"].astype(str).to_numpy(),
            "category": items.loc[item_ids, "category"].astype(str).to_numpy(),
            "v_hat": np.broadcast_to(np.asarray(v_hat, dtype=float), len(frames)).copy(),
            "v_std": np.nan,
            "V_recon": np.broadcast_to(np.asarray(v_recon, dtype=float), len(frames)).copy(),
            "V_est_ml": np.asarray(v_est_ml, dtype=float),
            "gt_volume_ml": items.loc[item_ids, "gt_volume_ml"].astype(float).to_numpy(),
            "headline": _headline_flags(frames, seed).to_numpy(),
        }
    )
    return out[list(PREDICTION_COLUMNS)]


def _train_volumes(items: pd.DataFrame) -> pd.DataFrame:
    train = items[items["split"].astype(str) == "train"]
    if train.empty:
        raise InputError("items sheet has no training items to take a mean from")
    return train


# --------------------------------------------------------------------------- mean baselines


def _test_frames(items: pd.DataFrame, frames: pd.DataFrame) -> pd.DataFrame:
    known = frames["item_id"].astype(str).isin(items.index)
    if not known.all():
        unknown = sorted(set(frames.loc[~known, "item_id"].astype(str)))
        raise InputError(
            f"frames name items missing from the items sheet: {unknown[:5]}", item=unknown[0]
        )
    split = items.loc[frames["item_id"].astype(str), "split"].astype(str).to_numpy()
    return frames[split == "test"]


def dataset_mean(items: pd.DataFrame, frames_test: pd.DataFrame, seed: int = 0) -> pd.DataFrame:
    """Predict the mean training volume (mL) for every test frame (frames of train items are skipped)."""
    items = _items_by_id(items)
    frames_test = _test_frames(items, frames_test)
    mean_ml = float(_train_volumes(items)["gt_volume_ml"].astype(float).mean())
    return _prediction_frame(frames_test, items, np.full(len(frames_test), mean_ml), seed)


def category_mean(items: pd.DataFrame, frames_test: pd.DataFrame, seed: int = 0) -> pd.DataFrame:
    """Predict the mean training volume (mL) of the item's category; unseen categories get the dataset mean."""
    items = _items_by_id(items)
    frames_test = _test_frames(items, frames_test)
    train = _train_volumes(items)
    by_category = train.groupby(train["category"].astype(str))["gt_volume_ml"].mean()
    fallback = float(train["gt_volume_ml"].astype(float).mean())
    categories = items.loc[frames_test["item_id"].astype(str), "category"].astype(str)
    estimates = categories.map(by_category).fillna(fallback).astype(float).to_numpy()
    return _prediction_frame(frames_test, items, estimates, seed)


def typical_portion(
    items: pd.DataFrame, frames_test: pd.DataFrame, foods: Mapping[str, FoodSpec], seed: int = 0, log=print
) -> pd.DataFrame:
    """Predict the category's typical portion (the middle of its range in the foods table).

    Uses no training data. A category the table lacks gets the mean training volume, with a note.
    """
    # Imported here: the shapes bring trimesh (~1.8 s), which train and predict jobs (geom_cues,
    # write_predictions) and the other baselines never need.
    from .synthfood.shapes import typical_volume_ml

    items = _items_by_id(items)
    frames_test = _test_frames(items, frames_test)
    categories = items.loc[frames_test["item_id"].astype(str), "category"].astype(str)
    typical = {c: typical_volume_ml(foods[c]) for c in sorted(set(categories)) if c in foods}
    missing = sorted(set(categories) - set(typical))
    if missing:
        log(f"typical_portion: categories {missing} are not in the foods table; they get the mean training volume")
    fallback = float(_train_volumes(items)["gt_volume_ml"].astype(float).mean())
    estimates = categories.map(typical).fillna(fallback).astype(float).to_numpy()
    return _prediction_frame(frames_test, items, estimates, seed)


# --------------------------------------------------------------------------- reference objects (coin)

def _note_skipped(skipped: pd.DataFrame, message: str, log) -> None:
    """Log ``message`` (``{n}``: how many) with the first five skipped photos, when there are any."""
    if len(skipped):
        names = ", ".join(f"{i}/{f}" for i, f in zip(skipped.item_id[:5], skipped.frame_id[:5]))
        more = " ..." if len(skipped) > 5 else ""
        log(f"{message.format(n=len(skipped))} ({names}{more})")


@dataclass(frozen=True)
class ReferenceStudy:
    """The photos a coin method fits and predicts, each with its reference-scaled food extent."""

    items: pd.DataFrame  # by item_id
    train: pd.DataFrame  # training photos that show the reference
    test: pd.DataFrame  # test photos that show it (the others get no prediction)


def reference_study(
    items: pd.DataFrame,
    frames: pd.DataFrame,
    mask_paths: Mapping[tuple[str, str], str],
    kinds: Mapping[str, str] | None = None,
    kind: str = "coin",
    what: str = "coin_prior",
    log=print,
    extents: pd.DataFrame | None = None,
) -> ReferenceStudy:
    """Measure every photo's food extent at its reference's scale; say which test photos lack one.

    ``kinds`` maps reference names to their kind; only references of ``kind`` count (None: any).
    ``extents``: :func:`reference_scaled_extents` of ``frames``, where already measured.
    """
    items = _items_by_id(items)
    frames = frames.copy()
    frames["item_id"] = frames["item_id"].astype(str)
    frames["frame_id"] = frames["frame_id"].astype(str)
    frames = frames.join(reference_scaled_extents(frames, mask_paths, kinds, kind) if extents is None else extents)
    frames["view"] = view_of(frames)
    frames["category"] = items.loc[frames["item_id"], "category"].astype(str).to_numpy()
    split = items.loc[frames["item_id"], "split"].astype(str).to_numpy()
    seen = np.isfinite(frames["m_per_px"].to_numpy(dtype=float))
    train, test = frames[(split == "train") & seen], frames[(split == "test") & seen]
    if train.empty:
        raise NothingToFit(f"{what} needs training photos that show a {kind} to fit its correction")
    _note_skipped(frames[(split == "test") & ~seen], f"{what}: {{n}} test photo(s) show no {kind} and are skipped", log)
    return ReferenceStudy(items=items, train=train, test=test)


def _metric_ml(rows: pd.DataFrame) -> np.ndarray:
    """(food area in m²)^1.5 in mL per photo."""
    return rows["area_m2"].to_numpy(dtype=float) ** 1.5 * ML_PER_CUBIC_METRE


def fit_coin_prior(study: ReferenceStudy, family_of: Mapping[str, str] | None = None) -> ReferencePriors:
    """coin_prior's corrections, fitted on the study's training photos; ``family_of`` gives the
    shape family of every category the foods table knows (:func:`foods.shape_families`)."""
    train = study.train
    return ReferencePriors.from_photos(
        train.category,
        train.view,
        _metric_ml(train),
        study.items.loc[train.item_id, "gt_volume_ml"],
        train.item_id,
        family_of=family_of,
    )


def coin_prior(study: ReferenceStudy, seed: int = 0, family_of: Mapping[str, str] | None = None) -> pd.DataFrame:
    """Reference-object scaling: V = c(category, view) · (food area in m²)^1.5 · 10^6 mL.

    The correction c is the geometric mean of V_gt / V_metric over the training photos of that
    category and view, else all foods' of that view times the category's offset from it, else of
    that category; for a category no training photo shows, of its shape family (``family_of``) in
    the same way; else of all (:class:`priors.ReferencePriors`). Photos without the reference are
    skipped with a note (they get no prediction).
    """
    items, test = study.items, study.test
    fit = fit_coin_prior(study, family_of)
    corrections = np.exp(fit.log_corrections(test.category, test.view))
    v_est = _metric_ml(test) * corrections
    out = _prediction_frame(test, items, v_est, seed)
    out["m_per_px"] = test["m_per_px"].to_numpy()
    out["correction"] = corrections
    return out


def _one_hot(values, names: Sequence[str]) -> np.ndarray:
    """(len(values), len(names)) indicator columns; a value outside ``names`` is all zeros."""
    return (np.asarray(values)[:, None] == np.asarray(names)[None, :]).astype(float)


def _ridge_design(rows: pd.DataFrame, categories: list[str], views: list[str]) -> np.ndarray:
    """[reference features per view | category one-hot | view one-hot] (no intercept column)."""
    feats = rows[list(REFERENCE_FEATURES)].to_numpy(dtype=float)
    blocks = [feats * (rows["view"].to_numpy() == v)[:, None] for v in views]
    blocks.append(_one_hot(rows["category"].to_numpy(), categories))
    blocks.append(_one_hot(rows["view"].to_numpy(), views))
    return np.hstack(blocks)


def _ridge_fit(x: np.ndarray, y: np.ndarray, penalty: float) -> tuple[np.ndarray, float, np.ndarray, np.ndarray]:
    """Ridge on standardized columns with an unpenalized intercept: (weights, intercept, mean, scale)."""
    mean, scale = x.mean(axis=0), x.std(axis=0)
    scale = np.where(scale > 1e-12, scale, 1.0)
    z = (x - mean) / scale
    y_mean = float(y.mean())
    weights = np.linalg.solve(z.T @ z + penalty * np.eye(z.shape[1]), z.T @ (y - y_mean))
    return weights, y_mean, mean, scale


def _ridge_predict(fit, x: np.ndarray) -> np.ndarray:
    weights, intercept, mean, scale = fit
    return intercept + ((x - mean) / scale) @ weights


RIDGE_PENALTIES: tuple[float, ...] = (0.01, 0.1, 1.0, 3.0, 10.0, 30.0, 100.0)


def _cv_penalty(
    x: np.ndarray, y: np.ndarray, groups: np.ndarray, categories: np.ndarray, seed: int, folds: int
) -> tuple[float, float]:
    """The RIDGE_PENALTIES entry with the lowest MAPE of exp(y) in ``folds``-fold CV that never
    splits a group (an item), and that MAPE. The folds are stratified by the groups' categories
    (:func:`folds.stratified_folds`), as the cross_validate rules' are."""
    fold_of = stratified_folds(np.asarray(groups, dtype=str), np.asarray(categories, dtype=str), folds, seed)
    fold = np.asarray([fold_of[str(g)] for g in groups])
    scores = {}
    for penalty in RIDGE_PENALTIES:
        errors = []
        for k in range(folds):
            held = fold == k
            if held.all() or not held.any():
                continue
            estimate = np.exp(_ridge_predict(_ridge_fit(x[~held], y[~held], penalty), x[held]))
            errors.append(np.abs(estimate - np.exp(y[held])) / np.exp(y[held]))
        scores[penalty] = float(np.mean(np.concatenate(errors))) if errors else float("nan")
    best = min(RIDGE_PENALTIES, key=lambda p: (scores[p] if math.isfinite(scores[p]) else float("inf"), p))
    return best, scores[best]


def coin_ridge(study: ReferenceStudy, seed: int = 0, folds: int = 5, log=print) -> pd.DataFrame:
    """A ridge regression of log V on the coin-scaled food extent (per view), category and view.

    The penalty is the one of RIDGE_PENALTIES with the lowest mean absolute percentage error in
    item-wise ``folds``-fold cross-validation on the training photos (a fold never splits an item).
    """
    items, train, test = study.items, study.train, study.test
    categories = sorted(set(train.category))
    views = sorted(set(train.view))
    x_train = _ridge_design(train, categories, views)
    y_train = np.log(items.loc[train.item_id, "gt_volume_ml"].to_numpy(dtype=float))
    best, score = _cv_penalty(x_train, y_train, train.item_id.to_numpy(), train.category.to_numpy(), seed, folds)
    log(f"coin_ridge: penalty {best:g} by {folds}-fold item-wise CV (MAPE {100 * score:.1f}% on held-out training photos)")
    fit = _ridge_fit(x_train, y_train, best)
    v_est = np.exp(_ridge_predict(fit, _ridge_design(test, categories, views)))
    out = _prediction_frame(test, items, v_est, seed)
    out["m_per_px"] = test["m_per_px"].to_numpy()
    return out


@dataclass(frozen=True)
class TwoViewFit:
    """coin_two_view's ridge: log V from an item's coin-scaled extent seen from the top and from
    the side (:func:`extents.view_means`'s columns) and its category (one-hot; another is zeros)."""

    METHOD: ClassVar[str] = "coin_two_view"
    categories: tuple[str, ...]
    weights: np.ndarray
    intercept: float
    mean: np.ndarray
    scale: np.ndarray
    penalty: float
    items: int

    def predict(self, table: pd.DataFrame, categories: Sequence[str]) -> np.ndarray:
        """Volumes (mL) of the items of ``table`` (one row each, both views), of ``categories``."""
        x = np.hstack([table.to_numpy(dtype=float), _one_hot(np.asarray(categories, dtype=str), list(self.categories))])
        return np.exp(_ridge_predict((self.weights, self.intercept, self.mean, self.scale), x))

    def to_dict(self) -> dict:
        return {
            "method": self.METHOD,
            "categories": list(self.categories),
            "weights": self.weights.tolist(),
            "intercept": self.intercept,
            "mean": self.mean.tolist(),
            "scale": self.scale.tolist(),
            "penalty": self.penalty,
            "training_items": self.items,
        }

    @classmethod
    def from_dict(cls, data: Mapping) -> "TwoViewFit":
        arrays = {k: np.asarray(data[k], dtype=float) for k in ("weights", "mean", "scale")}
        return cls(tuple(data["categories"]), intercept=float(data["intercept"]), penalty=float(data["penalty"]),
                   items=int(data["training_items"]), **arrays)


def fit_coin_two_view(study: ReferenceStudy, seed: int = 0, folds: int = 5, log=print) -> TwoViewFit:
    """coin_two_view's ridge on the training items with both a top and a side photo that show a
    coin, its penalty chosen as for coin_ridge, by item-wise CV on those items."""
    items, train_table = study.items, two_view_table(study.train)
    if len(train_table) < 2:
        raise NothingToFit(
            f"coin_two_view needs training items with both a top and a side photo that show a coin; "
            f"{len(train_table)} found"
        )
    categories = sorted(set(items.loc[train_table.index, "category"].astype(str)))
    x_train = np.hstack([train_table.to_numpy(dtype=float), _one_hot(items.loc[train_table.index, "category"].astype(str).to_numpy(), categories)])
    y_train = np.log(items.loc[train_table.index, "gt_volume_ml"].to_numpy(dtype=float))
    best, score = _cv_penalty(
        x_train, y_train, train_table.index.to_numpy(), items.loc[train_table.index, "category"].to_numpy(), seed, folds
    )
    log(
        f"coin_two_view: {len(train_table)} training items with both views; penalty {best:g} by "
        f"{folds}-fold item-wise CV (MAPE {100 * score:.1f}% on held-out training items)"
    )
    weights, intercept, mean, scale = _ridge_fit(x_train, y_train, best)
    return TwoViewFit(tuple(categories), weights, intercept, mean, scale, best, len(train_table))


def coin_two_view(study: ReferenceStudy, seed: int = 0, folds: int = 5, log=print) -> pd.DataFrame:
    """One estimate per item from a top and a side photo, each scaled by its coin.

    A ridge regression of log V on the coin-scaled extent (REFERENCE_FEATURES) of the item's top
    photos and of its side photos (each the mean over that view's photos), plus the category
    (:func:`fit_coin_two_view`). Every test photo of an item gets the item's estimate; test
    items without a top and a side photo showing the coin are skipped with a note. Not a
    single-photo method: it needs both photos of the food.
    """
    return _two_view_predictions(study, fit_coin_two_view(study, seed, folds, log), "coin_two_view", seed, log)


def _two_view_predictions(study: ReferenceStudy, fit, what: str, seed: int, log) -> pd.DataFrame:
    """A two-photo fit's estimate of each test item with both views, on every photo of it."""
    items, test = study.items, study.test
    test_table = two_view_table(test)
    has_both = test.item_id.isin(test_table.index).to_numpy()
    _note_skipped(test[~has_both], what + ": {n} test photo(s) of items without both a top and a side photo with a coin are skipped", log)
    per_item = pd.Series(fit.predict(test_table, items.loc[test_table.index, "category"].astype(str).to_numpy()), index=test_table.index)
    rows = test[has_both]
    return _prediction_frame(rows, items, per_item.loc[rows.item_id].to_numpy(), seed)


def fit_coin_fill(study: ReferenceStudy, foods: Mapping[str, FoodSpec], log=print) -> FillFit:
    """coin_fill's factors (:mod:`realscale.fill`): each category's fill from its meshes, every
    category of the foods table and of the items, and the photo factors from the training items
    with both a top and a side photo that show a coin."""
    items, train_table = study.items, two_view_table(study.train)
    fills = fill_factors(foods, [*foods, *items.category.astype(str)])
    categories = items.loc[train_table.index, "category"].astype(str).to_numpy()
    fit = fit_fill(train_table, categories, items.loc[train_table.index, "gt_volume_ml"].to_numpy(dtype=float), fills)
    log(
        f"coin_fill: photo factor {fit.photo_factor:.3f} from {fit.items} training items with both views"
        f"{'' if fit.items else ' (none: the meshes alone)'}; {len(fit.by_category)} categories with their own"
    )
    return fit


def coin_fill(study: ReferenceStudy, foods: Mapping[str, FoodSpec], seed: int = 0, log=print) -> pd.DataFrame:
    """One estimate per item from a top and a side photo, each scaled by its coin: the top's area
    times the side's height times the shape's fill and the photo factor (:func:`fit_coin_fill`).
    Every test photo of an item gets the item's estimate; it needs both photos of the food."""
    return _two_view_predictions(study, fit_coin_fill(study, foods, log), "coin_fill", seed, log)


# --------------------------------------------------------------------------- plate prior


def _plate_major_px_in_frame_pixels(row: pd.Series, config: PlatePriorConfig) -> float:
    """Plate major axis in the frame's pixel units (the unit of the mask the recon was built from)."""
    path = cell_text(row.get("plate_mask")) or None
    if path is None:
        raise InputError(
            "frame has no plate mask; plate_prior needs one",
            item=str(row["item_id"]),
            frame=str(row["frame_id"]),
        )
    mask = load_image(path, mode="L", max_side=config.max_mask_side)
    try:
        major = fit_ellipse_major_axis_px(mask)
    except InputError as exc:
        raise InputError(
            f"{exc.message} in {path}",
            path=path,
            item=str(row["item_id"]),
            frame=str(row["frame_id"]),
        ) from exc
    frame_width = (
        float(row["width"])
        if "width" in row and pd.notna(row.get("width"))
        else float(mask.shape[1])
    )
    return major * frame_width / mask.shape[1]


def _recon_volume_px3(sidecars: Mapping, item_id: str, frame_id: str) -> tuple[float, float]:
    """(V_recon in canonical units^3, reconstruction volume in pixel^3) from a silhouette sidecar."""
    sidecar = sidecars.get((item_id, frame_id))
    if sidecar is None:
        raise InputError("no reconstruction sidecar for this frame", item=item_id, frame=frame_id)
    try:
        v_recon = float(sidecar["V_recon"])
        pixels_per_unit = float(sidecar["pixels_per_unit"])
    except (KeyError, TypeError, ValueError) as exc:
        raise InputError(
            f"reconstruction sidecar lacks V_recon/pixels_per_unit: {exc}",
            item=item_id,
            frame=frame_id,
        ) from exc
    if not (v_recon > 0 and pixels_per_unit > 0 and np.isfinite(v_recon * pixels_per_unit)):
        raise InputError(
            f"reconstruction sidecar has V_recon={v_recon}, pixels_per_unit={pixels_per_unit}; both must be > 0",
            item=item_id,
            frame=frame_id,
        )
    return v_recon, v_recon * pixels_per_unit**3


def metric_volume_ml(volume_px3: float, plate_diameter_m: float, plate_major_px: float) -> float:
    """Volume in mL of a reconstruction of ``volume_px3`` pixel^3, given the plate's size in metres and pixels."""
    metres_per_px = plate_diameter_m / plate_major_px
    return float(volume_px3 * metres_per_px**3 * ML_PER_CUBIC_METRE)


def _pool_ratios(ratios: np.ndarray, how: str) -> float:
    if how == "geometric_mean":
        return float(np.exp(np.mean(np.log(ratios))))
    if how == "median":
        return float(np.median(ratios))
    raise ConfigError(f"plate_prior correction must be 'geometric_mean' or 'median', got {how!r}")


def _frame_diameters(frames: pd.DataFrame, variant: str, nominal_m: float) -> np.ndarray:
    if variant == "nominal":
        return np.full(len(frames), nominal_m)
    diameters = frames["plate_diameter_m"].astype(float).to_numpy()
    bad = ~(np.isfinite(diameters) & (diameters > 0))
    if bad.any():
        row = frames[bad].iloc[0]
        raise InputError(
            "plate_prior_true needs the photo's plate_diameter_m (metres)",
            item=str(row["item_id"]),
            frame=str(row["frame_id"]),
        )
    return diameters


def plate_prior_predictions(
    items: pd.DataFrame,
    frames: pd.DataFrame,
    recon_sidecars: Mapping[tuple[str, str], Mapping],
    variant: str,
    config: PlatePriorConfig = PlatePriorConfig(),
    seed: int = 0,
    log=print,
) -> pd.DataFrame:
    """Plate-scaled volumes (mL) for every test frame with a plate; ``variant`` is "nominal" or "true" (upper bound).

    A photo whose reconstructed frame has no plate mask (no plate was found) is left out, with a note.

    ``frames`` holds train and test frames; training frames fit the per-category correction
    V_gt / V_metric (and the nominal diameter). ``recon_sidecars[(item_id, frame_id)]`` is the
    silhouette sidecar with V_recon and pixels_per_unit. Where ``frames`` has a ``pair_frame``
    column (only some frames reconstructed), a photo is scaled through its pair frame's
    reconstruction and that frame's plate, the photo whose pixels the reconstruction is in.
    Columns: the predictions CSV, plus ``plate_major_px``, ``plate_diameter_used_m``,
    ``correction`` and ``upper_bound``.
    """
    if variant not in PLATE_PRIOR_VARIANTS:
        raise ConfigError(
            f"plate_prior variant must be one of {PLATE_PRIOR_VARIANTS}, got {variant!r}"
        )
    items = _items_by_id(items)
    plates = _PlateFrames.of(items, frames, variant, log)
    nominal_m = _nominal_diameter_m(plates.train, variant, config)

    def uncorrected(keys: list[tuple[str, str]]) -> pd.DataFrame:
        return _uncorrected_volumes(keys, plates.by_key, recon_sidecars, variant, nominal_m, config)

    train_keys = sorted(set(plates.train["source_key"]))
    correct = _plate_correction(items, train_keys, uncorrected(train_keys), plates.views, config)
    test = plates.test
    test_keys = list(test["source_key"])
    test_metric = uncorrected(sorted(set(test_keys))).loc[test_keys]
    test_categories = items.loc[test["item_id"], "category"].astype(str).to_numpy()
    correction = np.array(
        [correct(category, view) for category, view in zip(test_categories, plates.views.loc[test_keys].to_numpy())],
        dtype=float,
    )
    v_est = test_metric["V_metric_ml"].to_numpy() * correction
    v_recon = test_metric["V_recon"].to_numpy()
    out = _prediction_frame(test, items, v_est, seed, v_hat=v_est / v_recon, v_recon=v_recon)
    out["plate_major_px"] = test_metric["plate_major_px"].to_numpy()
    out["plate_diameter_used_m"] = test_metric["diameter_m"].to_numpy()
    out["correction"] = correction
    out["upper_bound"] = variant == "true"
    return out


@dataclass(frozen=True)
class _PlateFrames:
    """The frames the plate prior scales: each with the key of the frame whose plate and
    reconstruction it goes through, split into training and test frames that have a plate."""

    by_key: pd.DataFrame  # one row per (item_id, frame_id)
    train: pd.DataFrame
    test: pd.DataFrame
    views: pd.Series  # each frame's view ("" where the photos do not say), by (item_id, frame_id)

    @classmethod
    def of(cls, items: pd.DataFrame, frames: pd.DataFrame, variant: str, log) -> "_PlateFrames":
        frames = frames.copy()
        frames["item_id"] = frames["item_id"].astype(str)
        frames["frame_id"] = frames["frame_id"].astype(str)
        unknown = sorted(set(frames["item_id"]) - set(items.index))
        if unknown:
            raise InputError(
                f"frames name items missing from the items sheet: {unknown[:5]}", item=unknown[0]
            )
        if "pair_frame" in frames.columns:
            source_frame = frames["pair_frame"].where(frames["pair_frame"].notna(), frames["frame_id"])
        else:
            source_frame = frames["frame_id"]
        frames["source_key"] = list(zip(frames["item_id"], source_frame.astype(str)))
        by_key = frames.drop_duplicates(["item_id", "frame_id"]).set_index(["item_id", "frame_id"])
        plate_masks = by_key["plate_mask"] if "plate_mask" in by_key else pd.Series(dtype=object)
        has_plate = np.array(
            [key not in plate_masks.index or cell_text(plate_masks.loc[key]) != "" for key in frames["source_key"]]
        )  # a source frame missing from the sheet is named by _uncorrected_volumes
        split = items.loc[frames["item_id"], "split"].astype(str).to_numpy()
        message = f"plate_prior_{variant}: {{n}} test photo(s) have no plate mask and are skipped"
        _note_skipped(frames[(split == "test") & ~has_plate], message, log)
        train, test = frames[(split == "train") & has_plate], frames[(split == "test") & has_plate]
        if train.empty:
            raise NothingToFit("plate_prior needs training frames with a plate mask to fit its correction")
        views = by_key["view"].map(cell_text) if "view" in by_key else pd.Series("", index=by_key.index)
        return cls(by_key, train, test, views)


def _nominal_diameter_m(train: pd.DataFrame, variant: str, config: PlatePriorConfig) -> float:
    """The plate diameter the nominal variant assumes: the config's, else the training frames' median."""
    nominal_m = config.nominal_diameter_m
    if variant == "nominal" and nominal_m is None:
        if "plate_diameter_m" in train:
            known = train["plate_diameter_m"].astype(float)
        else:
            known = pd.Series(dtype=float)
        known = known[np.isfinite(known) & (known > 0)]
        if known.empty:
            raise InputError(
                "no training frame gives plate_diameter_m; set a nominal plate diameter"
            )
        nominal_m = float(known.median())
    return float("nan") if nominal_m is None else float(nominal_m)


def _uncorrected_volumes(
    keys: list[tuple[str, str]],
    by_key: pd.DataFrame,
    recon_sidecars: Mapping[tuple[str, str], Mapping],
    variant: str,
    nominal_m: float,
    config: PlatePriorConfig,
) -> pd.DataFrame:
    """Metric volume (mL) of each reconstructed frame, before the category correction."""
    missing = [key for key in keys if key not in by_key.index]
    if missing:
        raise InputError(
            "pair frame is not in the frames sheet", item=missing[0][0], frame=missing[0][1]
        )
    sources = by_key.loc[keys].reset_index()
    diameters = _frame_diameters(sources, variant, nominal_m)
    majors, recons, volumes = [], [], []
    for (_, row), diameter in zip(sources.iterrows(), diameters):
        major = _plate_major_px_in_frame_pixels(row, config)
        v_recon, volume_px3 = _recon_volume_px3(recon_sidecars, row["item_id"], row["frame_id"])
        majors.append(major)
        recons.append(v_recon)
        volumes.append(metric_volume_ml(volume_px3, diameter, major))
    return pd.DataFrame(
        {
            "plate_major_px": majors,
            "V_recon": recons,
            "V_metric_ml": volumes,
            "diameter_m": diameters,
        },
        index=pd.Index(keys, tupleize_cols=False),
    )


def _plate_correction(items: pd.DataFrame, train_keys: list, train_metric: pd.DataFrame, views: pd.Series,
                      config: PlatePriorConfig) -> Callable[[str, str], float]:
    """V_gt / V_metric pooled over the training frames: per category and view, else per category,
    else over all. A silhouette reconstructed from a top view and one from a side view are off by
    different factors, so where the photos say their view the correction is per category and view."""
    train_gt = items.loc[[item for item, _ in train_keys], "gt_volume_ml"].astype(float).to_numpy()
    ratios = train_gt / train_metric["V_metric_ml"].to_numpy()
    train_categories = items.loc[[item for item, _ in train_keys], "category"].astype(str).to_numpy()
    global_factor = _pool_ratios(ratios, config.correction)

    def pooled(labels) -> dict:
        groups: dict = {}
        for label, ratio in zip(labels, ratios):
            groups.setdefault(label, []).append(ratio)
        return {
            label: _pool_ratios(np.asarray(values), config.correction)
            for label, values in groups.items()
            if len(values) >= config.min_category_frames
        }

    by_category = pooled(train_categories)
    by_view = pooled(zip(train_categories, views.loc[train_keys].to_numpy()))
    return lambda category, view: by_view.get((category, view), by_category.get(category, global_factor))


# --------------------------------------------------------------------------- geometric cues


# --------------------------------------------------------------------------- one baseline by name


@dataclass
class BaselineInputs:
    """What the baselines read beside the sheets: the plate prior's reconstructions, the coin
    methods' food masks, the foods table and the reference objects. The coin-scaled extent of
    each frame and the reference objects' kinds are read once and kept, so cross-validation's
    folds do not read them again."""

    sidecars: dict = field(default_factory=dict)
    masks: dict = field(default_factory=dict)
    foods_table: str = ""
    references_table: str = ""
    _extents: pd.DataFrame | None = None
    _kinds: dict[str, str] | None = None

    @classmethod
    def from_paths(
        cls, sidecar_paths: Sequence[str] = (), mask_paths: Sequence[str] = (), foods_table: str = "", references_table: str = ""
    ) -> BaselineInputs:
        return cls(
            sidecars={item_frame_of(p): read_json(p) for p in sidecar_paths},
            masks={item_frame_of(p): p for p in mask_paths},
            foods_table=foods_table,
            references_table=references_table,
        )

    @classmethod
    def of_job(cls, inputs) -> BaselineInputs:
        """From a job's named inputs: ``sidecars``, ``masks`` (coin methods only), ``foods``, ``references``."""
        return cls.from_paths(list(inputs.sidecars), list(inputs.get("masks", [])), inputs.foods, inputs.references)

    def coin_study(self, items: pd.DataFrame, frames: pd.DataFrame, what: str, log) -> ReferenceStudy:
        """:func:`reference_study` of ``frames`` with the coins of the references table."""
        if self._kinds is None:
            self._kinds = {name: ref.kind for name, ref in load_references(self.references_table).items()}
        if self._extents is None or not frames.index.isin(self._extents.index).all():
            self._extents = reference_scaled_extents(frames, self.masks, self._kinds, "coin")
        extents = self._extents.loc[frames.index]
        return reference_study(items, frames, self.masks, self._kinds, "coin", what, log=log, extents=extents)


def baseline_predictions(
    method: str, items: pd.DataFrame, frames: pd.DataFrame, inputs: BaselineInputs, seed: int, log: Callable[[str], None] = print
) -> pd.DataFrame:
    """A non-learned baseline's predictions for every ``split == "test"`` frame, fitted on the
    ``split == "train"`` ones (the sheets as :func:`dataset.load_sheets` reads them)."""
    test = frames[frames.split == "test"]
    if method == "dataset_mean":
        return dataset_mean(items, test, seed)
    if method == "category_mean":
        return category_mean(items, test, seed)
    if method == "typical_portion":
        return typical_portion(items, test, load_foods(inputs.foods_table), seed, log=log)
    if method in COIN_METHODS:
        study = inputs.coin_study(items, frames, method, log)
        if method == "coin_prior":
            return coin_prior(study, seed=seed, family_of=_families(inputs.foods_table))
        if method == "coin_ridge":
            return coin_ridge(study, seed=seed, log=log)
        return _two_view_predictions(study, fit_two_photo(method, study, inputs.foods_table, seed, log), method, seed, log)
    if method in PLATE_METHODS:
        return plate_prior_predictions(items, frames, inputs.sidecars, method.removeprefix("plate_prior_"), seed=seed, log=log)
    raise InputError(f"unknown baseline {method!r}; known: {', '.join(BASELINE_METHODS)}")


def run_baseline(
    method: str, items_csv: str, frames_csv: str, sidecar_paths: Sequence[str], recon_frames_setting, seed: int,
    out_csv: str, log: Callable[[str], None] = print, *, mask_paths: Sequence[str] = (), foods_table: str = "", references_table: str = "",
) -> pd.DataFrame:
    """A non-learned baseline's predictions for every test photo (headline frame flagged).

    ``mask_paths`` (food masks) feed the coin methods; ``foods_table`` typical_portion;
    ``references_table`` says which reference objects are coins.
    """
    items, frames = load_sheets(items_csv, frames_csv, recon_frames_setting, seed)
    inputs = BaselineInputs.from_paths(sidecar_paths, mask_paths, foods_table, references_table)
    predictions = baseline_predictions(method, items, frames, inputs, seed, log)
    write_predictions(out_csv, predictions)
    log(f"{method}: {len(predictions)} test photos")
    return predictions


def cross_validate_baseline(
    method: str, items_csv: str, frames_csv: str, inputs: BaselineInputs, recon_frames_setting, seed: int,
    folds: int, fold_seed: int, log: Callable[[str], None] = print,
) -> pd.DataFrame:
    """Item-wise ``folds``-fold cross-validation of a baseline on the training items, in the folds
    that the learned methods' CV deals with the same seed (:func:`folds.training_item_folds`), so
    every method's CV figure is comparable. Each fold's items are held out of the fit in turn
    and predicted; the test split is never read. Returns the held-out photos' predictions with
    their ``fold``, one row per photo the baseline predicts.
    """
    if method not in BASELINE_METHODS:
        raise InputError(f"unknown baseline {method!r}; known: {', '.join(BASELINE_METHODS)}")
    items, frames = load_sheets(items_csv, frames_csv, recon_frames_setting, seed)
    items, frames = items[items.split.astype(str) == "train"], frames[frames.split.astype(str) == "train"]
    fold = training_item_folds(frames, folds, fold_seed)
    parts = []
    for k in range(int(folds)):
        held_items = frames.item_id.astype(str)[fold == k].unique()
        fitted_items = items.assign(split=np.where(items.item_id.astype(str).isin(held_items), "test", "train"))
        fitted_frames = frames.assign(split=np.where(fold == k, "test", "train"))
        try:
            part = baseline_predictions(method, fitted_items, fitted_frames, inputs, seed, log=log)
        except NothingToFit as exc:  # a small dataset's fold: its held-out photos get no estimate
            log(f"{method}: fold {k + 1}/{folds}: nothing to fit ({exc.message}); its {len(held_items)} held-out items are not predicted")
            continue
        log(f"{method}: fold {k + 1}/{folds}: {len(held_items)} items held out, {len(part)} photos predicted")
        parts.append(part.assign(fold=k))
    if not parts:
        raise NothingToFit(f"{method}: no fold of the training items has anything to fit")
    return pd.concat(parts, ignore_index=True)


def _families(foods_table: str) -> dict[str, str]:
    return shape_families(load_foods(foods_table)) if foods_table else {}


def two_view_fit_on_sheets(
    method: str, items_csv: str, frames_csv: str, inputs: BaselineInputs, recon_frames_setting, seed: int,
    log: Callable[[str], None] = print,
) -> TwoViewFit | FillFit:
    """A two-photo baseline (coin_two_view or coin_fill) fitted on the training items of the
    sheets: what an estimate of a top and a side photo of one food, each with a coin, reads."""
    items, frames = load_sheets(items_csv, frames_csv, recon_frames_setting, seed)
    return fit_two_photo(method, inputs.coin_study(items, frames, method, log), inputs.foods_table, seed, log)


def fit_two_photo(method: str, study: ReferenceStudy, foods_table: str, seed: int = 0, log=print) -> TwoViewFit | FillFit:
    """A two-photo baseline's fit (coin_fill's factors, or coin_two_view's ridge) on the study's
    training items; ``foods_table`` gives coin_fill its categories' shapes."""
    if method == "coin_fill":
        return fit_coin_fill(study, load_foods(foods_table) if foods_table else {}, log=log)
    return fit_coin_two_view(study, seed=seed, log=log)


def write_coin_prior_fit(
    items_csv: str, frames_csv: str, mask_paths: Sequence[str], references_table: str, recon_frames_setting, seed: int,
    out_json: str, log: Callable[[str], None] = print, foods_table: str = "",
) -> ReferencePriors:
    """coin_prior's fit on the training photos as JSON: what an estimate of a user's photo with a
    coin blends with (``blend``); ``foods_table`` gives the shape families of unseen categories."""
    items, frames = load_sheets(items_csv, frames_csv, recon_frames_setting, seed)
    study = BaselineInputs.from_paths(mask_paths=mask_paths, references_table=references_table).coin_study(items, frames, "coin_prior", log)
    fit = fit_coin_prior(study, _families(foods_table))
    write_json(out_json, {
        "method": "coin_prior",
        "priors": fit.to_dict(),
        "training_photos": int(len(study.train)),
        "categories": sorted(fit.by_category),
    })
    log(f"coin_prior: fitted on {len(study.train)} training photos that show a coin, {len(fit.by_category)} categories")
    return fit
