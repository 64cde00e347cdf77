"""Non-learned baselines and explicit geometric cues.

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
* ``geom_cues``: a handful of mask/plate/reference cues per photo for the ``pairwise_geom`` model.

Every function returns the predictions-CSV columns (see ``metrics.PREDICTION_COLUMNS``).
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping
from dataclasses import dataclass

import cv2
import numpy as np
import pandas as pd

from .dataset import frame_order
from .errors import ConfigError, InputError
from .foods import FoodSpec
from .io import load_image, write_csv
from .metrics import PREDICTION_COLUMNS
from .references import box_measure_px
from .segment import parse_box

ML_PER_CUBIC_METRE = 1e6
MASK_THRESHOLD = 127  # grey level above which a mask pixel is "on"
MIN_ELLIPSE_POINTS = 5  # cv2.fitEllipse needs at least five points
BORDER_MARGIN_PX = 0.5  # outline points this close to the image edge are crop, not rim
PLATE_PRIOR_VARIANTS: tuple[str, ...] = ("nominal", "true")


@dataclass(frozen=True)
class PlatePriorConfig:
    """Settings of the reference-object (plate) baseline."""

    correction: str = "geometric_mean"  # or "median": how V_gt / V_metric is pooled per category
    nominal_diameter_m: float | None = None  # None: median plate diameter of the training frames
    min_category_frames: int = 1  # fewer training frames than this fall back to the global factor
    max_mask_side: int | None = None  # downsize plate masks on load (pixel units are rescaled back)


# --------------------------------------------------------------------------- shared helpers


def choose_headline_frames(frames: pd.DataFrame, seed: int = 0) -> pd.Series:
    """Boolean Series marking each item's primary frame (``dataset.frame_order(...)[0]``).

    The same seeded frame the learned methods report as headline; independent of row order.
    """
    flags = pd.Series(False, index=frames.index)
    item_ids = frames["item_id"].astype(str)
    frame_ids = frames["frame_id"].astype(str)
    for item_id, group in frame_ids.groupby(item_ids, sort=True):
        primary = frame_order(item_id, sorted(set(group)), seed)[0]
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


def write_predictions(path: str | os.PathLike, predictions: pd.DataFrame) -> None:
    """Write a predictions table atomically after checking it has every contract column."""
    missing = [col for col in PREDICTION_COLUMNS if col not in predictions.columns]
    if missing:
        raise InputError(f"predictions for {path} lack columns {missing}", path=path)
    extra = [col for col in predictions.columns if col not in PREDICTION_COLUMNS]
    write_csv(path, predictions[list(PREDICTION_COLUMNS) + extra])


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

REFERENCE_FEATURES: tuple[str, ...] = ("log_sqrt_area_m", "log_box_w_m", "log_box_h_m")


def _cell(value) -> str:
    return "" if value is None or (isinstance(value, float) and value != value) else str(value).strip()


def reference_scaled_extents(
    frames: pd.DataFrame, mask_paths: Mapping[tuple[str, str], str], kinds: Mapping[str, str] | None = None, kind: str = "coin"
) -> pd.DataFrame:
    """Per frame: the food mask's extent in metres, scaled by the frame's reference object.

    ``kinds`` maps reference names to their kind; only references of ``kind`` count (None: any).
    Columns: ``m_per_px`` (NaN where the frame shows no such reference), ``area_m2``,
    ``box_w_m``, ``box_h_m`` and the logs in REFERENCE_FEATURES, indexed like ``frames``.
    """
    rows = []
    for _, frame in frames.iterrows():
        key = (str(frame["item_id"]), str(frame["frame_id"]))
        name, box_text = _cell(frame.get("ref_object")), _cell(frame.get("ref_box"))
        size = float(frame.get("ref_size_m", float("nan")) or float("nan"))
        usable = bool(name and box_text and math.isfinite(size)) and (kinds is None or kinds.get(name) == kind)
        if not usable:
            rows.append({"m_per_px": float("nan")})
            continue
        box = parse_box(box_text)
        if key not in mask_paths:
            raise InputError("no food mask for this frame (is it in the workflow's inputs?)", item=key[0], frame=key[1])
        food = _binary(load_image(mask_paths[key], mode="L"))
        if not food.any():
            raise InputError(f"food mask {mask_paths[key]} is empty", path=mask_paths[key], item=key[0], frame=key[1])
        rows_px, cols_px = np.nonzero(food)
        m_per_px = size / box_measure_px(box, "disc")
        area = float(food.sum()) * m_per_px**2
        width = float(cols_px.max() - cols_px.min() + 1) * m_per_px
        height = float(rows_px.max() - rows_px.min() + 1) * m_per_px
        rows.append(
            {
                "m_per_px": m_per_px,
                "area_m2": area,
                "box_w_m": width,
                "box_h_m": height,
                "log_sqrt_area_m": 0.5 * math.log(area),
                "log_box_w_m": math.log(width),
                "log_box_h_m": math.log(height),
            }
        )
    return pd.DataFrame(rows, index=frames.index, columns=["m_per_px", "area_m2", "box_w_m", "box_h_m", *REFERENCE_FEATURES])


def _view_of(frames: pd.DataFrame) -> pd.Series:
    if "view" not in frames:
        return pd.Series("", index=frames.index)
    return frames["view"].map(_cell)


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
) -> ReferenceStudy:
    """Measure every photo's food extent at its reference's scale; say which test photos lack one.

    ``kinds`` maps reference names to their kind; only references of ``kind`` count (None: any).
    """
    items = _items_by_id(items)
    frames = frames.copy()
    frames["item_id"] = frames["item_id"].astype(str)
    frames["frame_id"] = frames["frame_id"].astype(str)
    frames = frames.join(reference_scaled_extents(frames, mask_paths, kinds, kind))
    frames["view"] = _view_of(frames)
    frames["category"] = items.loc[frames["item_id"], "category"].astype(str).to_numpy()
    split = items.loc[frames["item_id"], "split"].astype(str).to_numpy()
    seen = np.isfinite(frames["m_per_px"].to_numpy(dtype=float))
    train, test = frames[(split == "train") & seen], frames[(split == "test") & seen]
    if train.empty:
        raise InputError(f"{what} needs training photos that show a {kind} to fit its correction")
    missing = frames[(split == "test") & ~seen]
    if len(missing):
        names = ", ".join(f"{i}/{f}" for i, f in zip(missing.item_id[:5], missing.frame_id[:5]))
        more = " ..." if len(missing) > 5 else ""
        log(f"{what}: {len(missing)} test photo(s) show no {kind} and are skipped ({names}{more})")
    return ReferenceStudy(items=items, train=train, test=test)


def coin_prior(study: ReferenceStudy, seed: int = 0) -> pd.DataFrame:
    """Reference-object scaling: V = c(category, view) · (food area in m²)^1.5 · 10^6 mL.

    The correction c is the geometric mean of V_gt / V_metric over the training photos of that
    category and view, else of that category, else of all. Photos without the reference are
    skipped with a note (they get no prediction).
    """
    items, train, test = study.items, study.train, study.test

    def metric_ml(rows: pd.DataFrame) -> np.ndarray:
        return rows["area_m2"].to_numpy(dtype=float) ** 1.5 * ML_PER_CUBIC_METRE

    log_ratio = np.log(items.loc[train.item_id, "gt_volume_ml"].to_numpy(dtype=float) / metric_ml(train))
    train = train.assign(log_ratio=log_ratio)
    by_both = train.groupby(["category", "view"]).log_ratio.mean().to_dict()
    by_category = train.groupby("category").log_ratio.mean().to_dict()
    overall = float(log_ratio.mean())
    corrections = np.exp(
        [by_both.get((c, v), by_category.get(c, overall)) for c, v in zip(test.category, test.view)]
    )
    v_est = metric_ml(test) * corrections
    out = _prediction_frame(test, items, v_est, seed)
    out["m_per_px"] = test["m_per_px"].to_numpy()
    out["correction"] = corrections
    return out


def _ridge_design(rows: pd.DataFrame, categories: list[str], views: list[str]) -> np.ndarray:
    """[reference features per view | category one-hot | view one-hot] (no intercept column)."""
    feats = rows[list(REFERENCE_FEATURES)].to_numpy(dtype=float)
    blocks = [feats * (rows["view"].to_numpy() == v)[:, None] for v in views]
    blocks.append((rows["category"].to_numpy()[:, None] == np.asarray(categories)[None, :]).astype(float))
    blocks.append((rows["view"].to_numpy()[:, None] == np.asarray(views)[None, :]).astype(float))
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
    train_items = np.asarray(sorted(set(train.item_id)))
    order = np.random.default_rng(seed).permutation(len(train_items))
    fold_of = {item: int(i % folds) for i, item in zip(range(len(order)), train_items[order])}
    fold = np.asarray([fold_of[i] for i in train.item_id])
    scores = {}
    for penalty in RIDGE_PENALTIES:
        errors = []
        for k in range(min(folds, len(train_items))):
            held = fold == k
            if held.all() or not held.any():
                continue
            fit = _ridge_fit(x_train[~held], y_train[~held], penalty)
            estimate = np.exp(_ridge_predict(fit, x_train[held]))
            errors.append(np.abs(estimate - np.exp(y_train[held])) / np.exp(y_train[held]))
        scores[penalty] = float(np.mean(np.concatenate(errors))) if errors else float("nan")
    best = min(RIDGE_PENALTIES, key=lambda p: (scores[p] if math.isfinite(scores[p]) else float("inf"), p))
    log(f"coin_ridge: penalty {best:g} by {folds}-fold item-wise CV (MAPE {100 * scores[best]:.1f}% on held-out training photos)")
    fit = _ridge_fit(x_train, y_train, best)
    v_est = np.exp(_ridge_predict(fit, _ridge_design(test, categories, views)))
    out = _prediction_frame(test, items, v_est, seed)
    out["m_per_px"] = test["m_per_px"].to_numpy()
    return out


# --------------------------------------------------------------------------- plate prior


def _binary(mask: np.ndarray) -> np.ndarray:
    mask = np.asarray(mask)
    if mask.ndim == 3:
        mask = mask.max(axis=2)
    if mask.dtype == bool:
        return mask.astype(np.uint8)
    threshold = 0.5 if mask.max(initial=0) <= 1 else MASK_THRESHOLD
    return (mask > threshold).astype(np.uint8)


def _plate_hull(plate_mask: np.ndarray) -> np.ndarray:
    """Convex hull (N, 1, 2) of the plate's largest outer contour; fills the food-occluded centre."""
    binary = _binary(plate_mask)
    contours, _ = cv2.findContours(binary, cv2.RETR_EXTERNAL, cv2.CHAIN_APPROX_NONE)
    if not contours:
        raise InputError("plate mask is empty")
    largest = max(contours, key=cv2.contourArea)
    return cv2.convexHull(largest)


def _hull_ellipse_axes_px(plate_mask: np.ndarray) -> tuple[float, float]:
    """(major, minor) full axis lengths in pixels of the ellipse fitted to the plate's outline."""
    hull = _plate_hull(plate_mask)
    if len(hull) >= MIN_ELLIPSE_POINTS:
        # Densify the hull's edges so long straight chords across occluded rims weigh like arcs.
        points = _densify(hull.reshape(-1, 2).astype(np.float64))
        # Where the photo crops the plate the outline runs along the image border: not plate rim.
        height, width = np.shape(plate_mask)[:2]
        inside = (
            (points[:, 0] > BORDER_MARGIN_PX)
            & (points[:, 0] < width - 1 - BORDER_MARGIN_PX)
            & (points[:, 1] > BORDER_MARGIN_PX)
            & (points[:, 1] < height - 1 - BORDER_MARGIN_PX)
        )
        if inside.sum() >= MIN_ELLIPSE_POINTS:
            points = points[inside]
        _, (axis_a, axis_b), _ = cv2.fitEllipse(points.astype(np.float32))
        major, minor = max(axis_a, axis_b), min(axis_a, axis_b)
    else:
        major = minor = 0.0
    if not (np.isfinite(major) and major > 0):
        raise InputError("plate mask is too small to fit an ellipse")
    # Contour points sit on the centres of the boundary pixels, half a pixel inside the edge.
    return float(major + 1.0), float(minor + 1.0)


def _densify(polygon: np.ndarray, step_px: float = 1.0) -> np.ndarray:
    closed = np.vstack([polygon, polygon[:1]])
    out = []
    for start, end in zip(closed[:-1], closed[1:]):
        count = max(1, int(math.ceil(np.linalg.norm(end - start) / step_px)))
        fractions = np.arange(count)[:, None] / count
        out.append(start + fractions * (end - start))
    return np.vstack(out)


def fit_ellipse_major_axis_px(plate_mask: np.ndarray) -> float:
    """Apparent major axis (full length, pixels) of the plate: ellipse fit to the convex hull of
    the largest outer contour, so food covering the centre or the rim does not shrink it."""
    return _hull_ellipse_axes_px(plate_mask)[0]


def _nonempty_path(value) -> str | None:
    if value is None or (isinstance(value, float) and math.isnan(value)):
        return None
    text = str(value).strip()
    return text or None


def _plate_major_px_in_frame_pixels(row: pd.Series, config: PlatePriorConfig) -> float:
    """Plate major axis in the frame's pixel units (the unit of the mask the recon was built from)."""
    path = _nonempty_path(row.get("plate_mask"))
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
        [key not in plate_masks.index or _nonempty_path(plate_masks.loc[key]) is not None for key in frames["source_key"]]
    )  # a source frame missing from the sheet is named by uncorrected() below
    split = items.loc[frames["item_id"], "split"].astype(str).to_numpy()
    plateless = frames[(split == "test") & ~has_plate]
    if len(plateless):
        names = ", ".join(f"{i}/{f}" for i, f in zip(plateless.item_id[:5], plateless.frame_id[:5]))
        log(f"plate_prior_{variant}: {len(plateless)} test photo(s) have no plate mask and are skipped ({names}{' ...' if len(plateless) > 5 else ''})")
    train, test = frames[(split == "train") & has_plate], frames[(split == "test") & has_plate]
    if train.empty:
        raise InputError("plate_prior needs training frames with a plate mask to fit its correction")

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
    nominal_m = float("nan") if nominal_m is None else float(nominal_m)

    def uncorrected(keys: list[tuple[str, str]]) -> pd.DataFrame:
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

    train_keys = sorted(set(train["source_key"]))
    train_metric = uncorrected(train_keys)
    train_gt = items.loc[[item for item, _ in train_keys], "gt_volume_ml"].astype(float).to_numpy()
    ratios = pd.Series(train_gt / train_metric["V_metric_ml"].to_numpy())
    train_categories = items.loc[[item for item, _ in train_keys], "category"].astype(str)
    global_factor = _pool_ratios(ratios.to_numpy(), config.correction)
    factors: dict[str, float] = {}
    for category, group in ratios.groupby(train_categories.to_numpy()):
        if len(group) >= config.min_category_frames:
            factors[category] = _pool_ratios(group.to_numpy(), config.correction)

    test_metric = uncorrected(sorted(set(test["source_key"]))).loc[list(test["source_key"])]
    test_categories = items.loc[test["item_id"], "category"].astype(str)
    correction = test_categories.map(factors).fillna(global_factor).to_numpy(dtype=float)
    v_est = test_metric["V_metric_ml"].to_numpy() * correction
    v_recon = test_metric["V_recon"].to_numpy()
    out = _prediction_frame(test, items, v_est, seed, v_hat=v_est / v_recon, v_recon=v_recon)
    out["plate_major_px"] = test_metric["plate_major_px"].to_numpy()
    out["plate_diameter_used_m"] = test_metric["diameter_m"].to_numpy()
    out["correction"] = correction
    out["upper_bound"] = variant == "true"
    return out


# --------------------------------------------------------------------------- geometric cues

GEOM_CUE_NAMES: tuple[str, ...] = (
    "food_area_frac",  # food pixels / image pixels
    "food_bbox_w_frac",  # food bounding-box width / image width
    "food_bbox_h_frac",  # food bounding-box height / image height
    "food_sqrt_area_frac",  # sqrt(food pixels) / image max side: a linear size in image units
    "has_plate",  # 1 when a plate mask was given and non-empty, else 0 (plate cues are then 0)
    "plate_major_frac",  # plate ellipse major axis / image max side
    "plate_minor_to_major",  # plate ellipse minor / major axis: cos of the camera's tilt to the plate
    "food_to_plate_area",  # food pixels / plate ellipse area (pi/4 * major * minor)
    "food_sqrt_area_to_plate_major",  # sqrt(food pixels) / plate major: food size in plate diameters
    "food_bbox_to_plate_major",  # max(food bbox side) / plate major axis
    "has_ref",  # 1 when the photo shows a reference object of known size (a coin), else 0
    "ref_major_frac",  # the reference's box measure / image max side
    "food_sqrt_area_m",  # sqrt(food pixels) in metres at the reference's scale
    "food_bbox_m",  # max(food bbox side) in metres at the reference's scale
    "log_food_area_m2",  # log of the food's area in m^2 (V ~ A^1.5 is linear in it)
    "has_known_plate",  # 1 when the plate is a known object of recorded size (ECUSTFD's two plates), else 0
    "food_sqrt_area_m_plate",  # sqrt(food pixels) in metres at the known plate's scale
    "log_food_area_m2_plate",  # log of the food's area in m^2 at the known plate's scale
)


def geom_cues(
    mask_path: str | os.PathLike,
    plate_mask_path: str | os.PathLike | None = None,
    ref_box: str | None = None,
    ref_size_m: float | None = None,
    plate_size_m: float | None = None,
) -> np.ndarray:
    """Explicit scale cues of one photo, float32 of shape (len(GEOM_CUE_NAMES),), in GEOM_CUE_NAMES order.

    ``ref_box`` ("x0,y0,x1,y1") and ``ref_size_m``: a reference object of known size in the photo.
    ``plate_size_m``: the plate's diameter where it is a known object (never a rendered plate's
    true size, which a photo does not tell).
    """
    food = _binary(load_image(mask_path, mode="L"))
    height, width = food.shape
    max_side = float(max(height, width))
    area = float(food.sum())
    if area == 0:
        raise InputError(f"food mask {mask_path} is empty", path=mask_path)
    rows, cols = np.nonzero(food)
    bbox_w = float(cols.max() - cols.min() + 1)
    bbox_h = float(rows.max() - rows.min() + 1)
    cues = dict.fromkeys(GEOM_CUE_NAMES, 0.0)
    cues.update(
        food_area_frac=area / (height * width),
        food_bbox_w_frac=bbox_w / width,
        food_bbox_h_frac=bbox_h / height,
        food_sqrt_area_frac=math.sqrt(area) / max_side,
    )
    plate_path = _nonempty_path(plate_mask_path)
    if plate_path is not None:
        plate = load_image(plate_path, mode="L")
        if plate.shape != food.shape:
            raise InputError(
                f"plate mask {plate_path} is {plate.shape[1]}x{plate.shape[0]} but food mask {mask_path} "
                f"is {width}x{height}",
                path=plate_path,
            )
        if _binary(plate).any():
            try:
                major, minor = _hull_ellipse_axes_px(plate)
            except InputError as exc:
                raise InputError(f"{exc.message} in {plate_path}", path=plate_path) from exc
            cues.update(
                has_plate=1.0,
                plate_major_frac=major / max_side,
                plate_minor_to_major=minor / major,
                food_to_plate_area=area / (math.pi / 4.0 * major * minor),
                food_sqrt_area_to_plate_major=math.sqrt(area) / major,
                food_bbox_to_plate_major=max(bbox_w, bbox_h) / major,
            )
            plate_size = float("nan") if plate_size_m is None else float(plate_size_m)
            if math.isfinite(plate_size) and plate_size > 0:
                m_per_px = plate_size / major
                cues.update(
                    has_known_plate=1.0,
                    food_sqrt_area_m_plate=math.sqrt(area) * m_per_px,
                    log_food_area_m2_plate=math.log(area * m_per_px**2),
                )
    box = parse_box(_cell(ref_box))
    size = float("nan") if ref_size_m is None else float(ref_size_m)
    if box is not None and math.isfinite(size) and size > 0:
        m_per_px = size / box_measure_px(box, "disc")
        cues.update(
            has_ref=1.0,
            ref_major_frac=box_measure_px(box, "disc") / max_side,
            food_sqrt_area_m=math.sqrt(area) * m_per_px,
            food_bbox_m=max(bbox_w, bbox_h) * m_per_px,
            log_food_area_m2=math.log(area * m_per_px**2),
        )
    return np.asarray([cues[name] for name in GEOM_CUE_NAMES], dtype=np.float32)
