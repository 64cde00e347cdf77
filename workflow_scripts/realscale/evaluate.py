"""The evaluate step: the predictions table, and the volume and energy metrics with the paper's
definitions (Vinod et al., "Size Matters").

* MAE (mL)   = mean |V_est - V_gt|
* MAPE (%)   = 100 * mean |V_est - V_gt| / V_gt
* Pearson r  = correlation of V_est with V_gt
* R^2        = 1 - SS_res / SS_tot, SS_res = sum (V_gt - V_est)^2, SS_tot = sum (V_gt - mean V_gt)^2
* cos theta  = <V_est, V_gt> / (|V_est| |V_gt|), the vectors running over test items

Undefined values (fewer than two items, zero variance, zero norm) are NaN, never an error.
"""

from __future__ import annotations

import os
from collections.abc import Callable, Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pandas as pd

from .errors import InputError
from .io import write_csv
from .methods import UPPER_BOUND_METHODS as UPPER_BOUND_BASELINES

Log = Callable[[str], None]

# (name, lower_ml, upper_ml, lower_inclusive, upper_inclusive); the paper's buckets.
# Edges: small = [0, 50), medium = [50, 300], large = (300, inf).
SIZE_BUCKETS: tuple[tuple[str, float, float, bool, bool], ...] = (
    ("small", 0.0, 50.0, True, False),
    ("medium", 50.0, 300.0, True, True),
    ("large", 300.0, float("inf"), False, False),
)
SIZE_BUCKET_ORDER: tuple[str, ...] = tuple(bucket[0] for bucket in SIZE_BUCKETS)

VOLUME_METRICS: tuple[str, ...] = ("MAE_ml", "MAPE_pct", "pearson_r", "R2", "cos_sim")
# Mass and kcal of an estimate use the category's density and energy, never the item's own.
ENERGY_METRICS: tuple[str, ...] = ("mass_MAE_g", "mass_MAPE_pct", "kcal_MAE", "kcal_MAPE_pct")
TABLE_METRICS: tuple[str, ...] = ("n_items",) + VOLUME_METRICS + ENERGY_METRICS
METHOD_KEYS: tuple[str, ...] = ("method", "encoder", "recon")

# Methods that see information a user would not have; tables flag them as upper bounds.
UPPER_BOUND_METHODS: frozenset[str] = frozenset({*UPPER_BOUND_BASELINES, "oracle"})
UPPER_BOUND_RECONS: frozenset[str] = frozenset({"oracle"})

PREDICTION_COLUMNS: tuple[str, ...] = (
    "item_id",
    "frame_id",
    "category",
    "v_hat",
    "v_std",
    "V_recon",
    "V_est_ml",
    "gt_volume_ml",
    "headline",
)


@dataclass(frozen=True)
class MetricsConfig:
    """Which rows count: the split evaluated and the frame protocol."""

    split: str | None = "test"  # None evaluates every item present in the predictions
    all_frames: bool = False  # False: the one headline frame per item (the paper's protocol)
    per_photo: bool = False  # every photo of every item counts once (n_items counts photos)


def _as_float_array(values) -> np.ndarray:
    return np.asarray(values, dtype=np.float64).reshape(-1)


def volume_metrics(est, gt) -> dict[str, float]:
    """MAE_ml, MAPE_pct, pearson_r, R2, cos_sim and n_items of estimates vs ground truth (mL).

    Pairs where either value is not finite are left out (``n_items`` counts the rest);
    a ground truth <= 0 is bad input since MAPE is undefined for it.
    """
    est = _as_float_array(est)
    gt = _as_float_array(gt)
    if est.shape != gt.shape:
        raise InputError(f"{est.size} estimates but {gt.size} ground truths")
    keep = np.isfinite(est) & np.isfinite(gt)
    est, gt = est[keep], gt[keep]
    if np.any(gt <= 0):
        raise InputError(f"ground-truth volumes must be > 0 mL, got min {gt.min():g}")
    n = int(est.size)
    out: dict[str, float] = {name: float("nan") for name in VOLUME_METRICS}
    out["n_items"] = n
    if n == 0:
        return out
    abs_err = np.abs(est - gt)
    out["MAE_ml"] = float(abs_err.mean())
    out["MAPE_pct"] = float(100.0 * (abs_err / gt).mean())
    if n >= 2:
        est_c, gt_c = est - est.mean(), gt - gt.mean()
        denom = np.sqrt((est_c**2).sum() * (gt_c**2).sum())
        if denom > 0:
            out["pearson_r"] = float((est_c * gt_c).sum() / denom)
        ss_tot = float((gt_c**2).sum())
        if ss_tot > 0:
            out["R2"] = float(1.0 - ((gt - est) ** 2).sum() / ss_tot)
    norm = float(np.linalg.norm(est) * np.linalg.norm(gt))
    if norm > 0:
        out["cos_sim"] = float(np.dot(est, gt) / norm)
    return out


def size_bucket(volume_ml: float) -> str:
    """The paper's size bucket of a volume in mL: small [0, 50), medium [50, 300], large (300, inf)."""
    volume = float(volume_ml)
    if not np.isfinite(volume) or volume < 0:
        raise InputError(f"volume {volume_ml!r} mL has no size bucket")
    for name, lower, upper, lower_inclusive, upper_inclusive in SIZE_BUCKETS:
        above = volume >= lower if lower_inclusive else volume > lower
        below = volume <= upper if upper_inclusive else volume < upper
        if above and below:
            return name
    raise AssertionError(f"SIZE_BUCKETS leave a gap at {volume} mL")  # the table is contiguous


def kcal_from_volume(volume_ml, density_g_per_ml, kcal_per_g):
    """Energy in kcal = volume (mL) * density (g/mL) * energy density (kcal/g); NaN propagates."""
    result = (
        np.asarray(volume_ml, dtype=np.float64)
        * np.asarray(density_g_per_ml, dtype=np.float64)
        * np.asarray(kcal_per_g, dtype=np.float64)
    )
    return float(result) if result.ndim == 0 else result


def _mae_and_mape(est, gt) -> tuple[float, float]:
    """(MAE, MAPE %) over the pairs that are both finite (MAPE over gt > 0); NaN where none."""
    est, gt = _as_float_array(est), _as_float_array(gt)
    keep = np.isfinite(est) & np.isfinite(gt)
    est, gt = est[keep], gt[keep]
    mae = float(np.abs(est - gt).mean()) if est.size else float("nan")
    positive = gt > 0
    mape = float(100.0 * (np.abs(est[positive] - gt[positive]) / gt[positive]).mean()) if positive.any() else float("nan")
    return mae, mape


def energy_metrics(est_kcal, gt_kcal, est_mass=None, gt_mass=None) -> dict[str, float]:
    """kcal_MAE and kcal_MAPE_pct (and mass_MAE_g and mass_MAPE_pct where masses are given) over
    items whose values are both finite (MAPE over gt > 0)."""
    out = dict(zip(("kcal_MAE", "kcal_MAPE_pct"), _mae_and_mape(est_kcal, gt_kcal)))
    if est_mass is not None:
        out.update(zip(("mass_MAE_g", "mass_MAPE_pct"), _mae_and_mape(est_mass, gt_mass)))
    return out


def load_predictions(
    path: str | os.PathLike, method: str, encoder: str = "", recon: str = ""
) -> pd.DataFrame:
    """Read one predictions CSV and tag it with the method/encoder/recon named by its path."""
    try:
        frame = pd.read_csv(path, dtype={"item_id": str, "frame_id": str, "category": str})
    except (OSError, pd.errors.ParserError, pd.errors.EmptyDataError) as exc:
        raise InputError(f"cannot read predictions {path}: {exc}", path=path) from exc
    missing = [col for col in PREDICTION_COLUMNS if col not in frame.columns]
    if missing:
        raise InputError(f"predictions {path} lack columns {missing}", path=path)
    frame["headline"] = _as_bool(frame["headline"], path)
    frame["method"], frame["encoder"], frame["recon"] = method, encoder, recon
    return frame


def _as_bool(column: pd.Series, path=None) -> pd.Series:
    if column.dtype == bool:
        return column
    text = column.astype(str).str.strip().str.lower()
    known = text.isin(["true", "false", "1", "0", "1.0", "0.0"])
    if not known.all():
        raise InputError(
            f"headline column holds non-boolean values {sorted(set(text[~known]))}", path=path
        )
    return text.isin(["true", "1", "1.0"])


def is_upper_bound(method: str, recon: str = "") -> bool:
    """True where the method or reconstructor sees information a user lacks (true plate size, gt mesh)."""
    return method in UPPER_BOUND_METHODS or recon in UPPER_BOUND_RECONS


def _item_level(
    pred_df: pd.DataFrame, items_df: pd.DataFrame, config: MetricsConfig
) -> pd.DataFrame:
    """One row per (method, encoder, recon, item) with V_est_ml and the item's ground truth."""
    if "method" not in pred_df.columns:
        raise InputError("predictions need a 'method' column (read them with load_predictions)")
    for col in ("item_id", "V_est_ml"):
        if col not in pred_df.columns:
            raise InputError(f"predictions lack column {col!r}")
    pred = pred_df.copy()
    for key in ("encoder", "recon"):
        if key not in pred.columns:
            pred[key] = ""
    pred[list(METHOD_KEYS)] = pred[list(METHOD_KEYS)].fillna("").astype(str)
    pred["item_id"] = pred["item_id"].astype(str)
    keys = list(METHOD_KEYS) + ["item_id"]
    if config.per_photo:
        per_item = pred[keys + ["frame_id", "V_est_ml"]]
    elif config.all_frames:
        per_item = pred.groupby(keys, as_index=False, sort=True)["V_est_ml"].mean()
    else:
        if "headline" not in pred.columns:
            raise InputError(
                "predictions lack the 'headline' column needed for the headline protocol"
            )
        per_item = pred[_as_bool(pred["headline"])][keys + ["V_est_ml"]]
        doubled = per_item.duplicated(keys)
        if doubled.any():
            first = per_item[doubled].iloc[0]
            raise InputError(
                f"method {first['method']!r} has more than one headline frame",
                item=first["item_id"],
            )
    items = items_df.copy()
    items["item_id"] = items["item_id"].astype(str)
    items = items.drop_duplicates("item_id").set_index("item_id")
    unknown = sorted(set(per_item["item_id"]) - set(items.index))
    if unknown:
        raise InputError(
            f"predictions name items missing from the items sheet: {unknown[:5]}", item=unknown[0]
        )
    merged = per_item.join(items, on="item_id", rsuffix="_items")
    if config.split is not None and "split" in merged.columns:
        merged = merged[merged["split"].astype(str) == config.split]
    merged = merged.copy()
    merged["size_bucket"] = [size_bucket(v) for v in merged["gt_volume_ml"]]
    # The items sheet's density and kcal/g are the category's (what an estimate knows); its
    # gt_mass_g and gt_kcal are the item's own, where the dataset weighed it.
    density = merged.get("density_g_per_ml", pd.Series(np.nan, index=merged.index)).astype(float)
    kcal_per_g = merged.get("kcal_per_g", pd.Series(np.nan, index=merged.index)).astype(float)
    merged["mass_est"] = merged["V_est_ml"].astype(float) * density
    merged["kcal_est"] = kcal_from_volume(merged["V_est_ml"], density, kcal_per_g)
    gt_mass = merged.get("gt_mass_g", pd.Series(np.nan, index=merged.index)).astype(float)
    merged["mass_gt"] = np.where(np.isfinite(gt_mass), gt_mass, merged["gt_volume_ml"].astype(float) * density)
    gt_kcal = merged.get("gt_kcal", pd.Series(np.nan, index=merged.index)).astype(float)
    merged["kcal_gt"] = np.where(np.isfinite(gt_kcal), gt_kcal, merged["mass_gt"] * kcal_per_g)
    return merged


def metrics_table(
    pred_df: pd.DataFrame,
    items_df: pd.DataFrame,
    group_cols: Sequence[str] = (),
    all_frames: bool = False,
    split: str | None = "test",
    per_photo: bool = False,
) -> pd.DataFrame:
    """One row per method/encoder/recon (and per group, e.g. ``("size_bucket",)`` or ``("category",)``).

    Columns: method, encoder, recon, *group_cols, protocol, upper_bound, n_items, MAE_ml (mL),
    MAPE_pct (%), pearson_r, R2, cos_sim, mass_MAE_g (g), mass_MAPE_pct (%), kcal_MAE (kcal),
    kcal_MAPE_pct (%). Ground truth comes
    from ``items_df``; ``all_frames`` first averages each item's V_est over all its frames, and
    ``per_photo`` counts every photo (frame) as its own sample.
    """
    config = MetricsConfig(split=split, all_frames=all_frames, per_photo=per_photo)
    merged = _item_level(pred_df, items_df, config)
    group_cols = list(group_cols)
    missing = [col for col in group_cols if col not in merged.columns]
    if missing:
        raise InputError(f"cannot group by {missing}: not in predictions or items sheet")
    keys = list(METHOD_KEYS) + group_cols
    rows = []
    for key_values, group in merged.groupby(keys, sort=True, dropna=False):
        row = dict(zip(keys, key_values))
        row["protocol"] = "per_photo" if per_photo else ("all_frames" if all_frames else "headline")
        row["upper_bound"] = is_upper_bound(row["method"], row["recon"])
        row.update(volume_metrics(group["V_est_ml"], group["gt_volume_ml"]))
        row.update(energy_metrics(group["kcal_est"], group["kcal_gt"], group["mass_est"], group["mass_gt"]))
        rows.append(row)
    columns = keys + ["protocol", "upper_bound"] + list(TABLE_METRICS)
    table = pd.DataFrame(rows, columns=columns)
    if "size_bucket" in group_cols and len(table):
        order = {name: rank for rank, name in enumerate(SIZE_BUCKET_ORDER)}
        table = table.sort_values(
            keys, key=lambda col: col.map(order) if col.name == "size_bucket" else col
        )
    return table.reset_index(drop=True)


def ablation_table(
    tables: Mapping[str, pd.DataFrame], ablation: str, metrics: Sequence[str] = TABLE_METRICS
) -> pd.DataFrame:
    """Stack metrics tables of one ablation (e.g. ``"views"``: {"m=5": t5, "m=25": t25}) into one tidy table.

    Columns: ablation, setting, then every non-metric key column of the inputs, then ``metrics``;
    settings keep the mapping's order.
    """
    if not tables:
        raise InputError(f"ablation {ablation!r} has no tables")
    parts = []
    for setting, table in tables.items():
        missing = [m for m in metrics if m not in table.columns]
        if missing:
            raise InputError(f"ablation {ablation!r} setting {setting!r} lacks metrics {missing}")
        part = table.copy()
        part.insert(0, "setting", setting)
        part.insert(0, "ablation", ablation)
        parts.append(part)
    tidy = pd.concat(parts, ignore_index=True)
    keys = [col for col in tidy.columns if col not in TABLE_METRICS]
    return tidy[keys + list(metrics)]


# --------------------------------------------------------------------------- the predictions table


def write_predictions(path: str | os.PathLike, predictions: pd.DataFrame) -> None:
    """Write a predictions table atomically after checking it has every contract column."""
    missing = [col for col in PREDICTION_COLUMNS if col not in predictions.columns]
    if missing:
        raise InputError(f"predictions for {path} lack columns {missing}", path=path)
    extra = [col for col in predictions.columns if col not in PREDICTION_COLUMNS]
    write_csv(path, predictions[list(PREDICTION_COLUMNS) + extra])


# --------------------------------------------------------------------------- the evaluate job


def _prediction_keys(path: str) -> tuple[str, str, str]:
    """(method, encoder, recon) from ``results/predictions/{encoder}/{recon}/{method}.csv`` or ``.../baselines/{method}.csv``."""
    p = Path(path)
    if p.parent.name == "baselines":
        return p.stem, "", ""
    return p.stem, p.parent.parent.name, p.parent.name


def load_all_predictions(prediction_paths: Sequence[str]) -> pd.DataFrame:
    """Every predictions table, keyed by method, encoder and recon (from its path)."""
    frames = [load_predictions(path, *_prediction_keys(path)) for path in prediction_paths]
    return pd.concat(frames, ignore_index=True)


def failed_items(items: pd.DataFrame, excluded: pd.DataFrame, predictions: pd.DataFrame) -> pd.DataFrame:
    """One row per item missing from the metrics: excluded by its input checks, or test items with no prediction."""
    columns = ["item_id", "category", "split", "stage", "path", "reason"]
    rows = [
        {"item_id": item, "category": group.category.iloc[0], "split": group.split.iloc[0], "stage": "input_check",
         "path": "; ".join(group.path), "reason": "; ".join(group.reason)}
        for item, group in excluded.groupby("item_id", sort=True)
    ]
    test_items = items[items.split == "test"]
    for _, row in test_items[~test_items.item_id.isin(set(predictions.item_id))].iterrows():
        rows.append({"item_id": row.item_id, "category": row.category, "split": "test", "stage": "predict",
                     "path": "", "reason": "no predictions (failed upstream)"})
    return pd.DataFrame(rows, columns=columns)


def evaluate_all(
    items_csv: str,
    excluded_csv: str,
    prediction_paths: Sequence[str],
    view_ablation_paths: Sequence[str],
    outputs: Mapping[str, str],
    main_encoder: str,
    main_recon: str,
    log: Log = print,
    datasets: Mapping[str, str] | None = None,
    notes: Sequence[str] = (),
) -> pd.DataFrame:
    """Write metrics.csv and every breakdown / ablation table; returns the headline table.

    ``datasets`` (``train_dataset``, ``test_dataset``) become columns of metrics.csv; ``notes``
    (e.g. methods left out for the dataset) go to the log.
    """
    for note in notes:
        log(f"note: {note}")
    items = pd.read_csv(items_csv, dtype={"item_id": str, "food_code": str})
    predictions = load_all_predictions(prediction_paths)
    headline = metrics_table(predictions, items)
    write_csv(outputs["metrics"], headline.assign(**dict(datasets or {})))
    write_csv(outputs["all_frames"], metrics_table(predictions, items, all_frames=True))
    write_csv(outputs["per_photo"], metrics_table(predictions, items, per_photo=True))
    write_csv(outputs["by_size"], metrics_table(predictions, items, group_cols=("size_bucket",)))
    write_csv(outputs["by_category"], metrics_table(predictions, items, group_cols=("category",)))
    if "dataset_split" not in items:  # an item sheet from before the column
        items["dataset_split"] = items["split"]
    write_csv(outputs["by_dataset_split"], metrics_table(predictions, items, group_cols=("dataset_split",)))

    views = {}
    for path in view_ablation_paths:
        m = Path(path).stem.rsplit("_m", 1)[1]
        views[f"m={m}"] = metrics_table(load_predictions(path, "pairwise", main_encoder, main_recon), items)
    write_csv(outputs["ablation_views"], ablation_table(views, "views"))

    def pick(rows: pd.DataFrame) -> dict[str, pd.DataFrame]:
        return {f"{r.method}/{r.encoder or '-'}/{r.recon or '-'}": headline.loc[[i]] for i, r in rows.iterrows()}

    learned = headline[headline.encoder != ""]
    main = learned[(learned.encoder == main_encoder) & (learned.recon == main_recon)]
    inputs = main[main.method.isin(["image_only", "render_only", "pairwise"])]
    encoders = learned[(learned.method == "pairwise") & (learned.recon == main_recon)]
    recons = learned[(learned.method == "pairwise") & (learned.encoder == main_encoder)]
    for key, rows in (("ablation_inputs", inputs), ("ablation_encoders", encoders), ("ablation_recon", recons)):
        write_csv(outputs[key], ablation_table(pick(rows), key.removeprefix("ablation_")) if len(rows) else pd.DataFrame())

    failed = failed_items(items, pd.read_csv(excluded_csv, dtype=str, keep_default_na=False), predictions)
    write_csv(outputs["failed"], failed)
    if len(failed):
        log(f"{len(failed)} item(s) left out of the metrics (see {outputs['failed']}): {', '.join(failed.item_id)}")
    log(headline[["method", "encoder", "recon", "n_items", "MAE_ml", "MAPE_pct", "R2"]].to_string(index=False))
    return headline


def cv_summary(predictions: pd.DataFrame, method: str, settings: Mapping, folds: int) -> dict:
    """The cross-validation figures: MAPE and MAE per photo, per item (the mean estimate of its
    photos) and per fold, with the settings they belong to."""
    per_item = predictions.groupby("item_id").agg(V_est_ml=("V_est_ml", "mean"), gt_volume_ml=("gt_volume_ml", "first"))

    def figures(table: pd.DataFrame) -> dict:
        metrics = volume_metrics(table.V_est_ml, table.gt_volume_ml)
        return {"MAPE_pct": metrics["MAPE_pct"], "MAE_ml": metrics["MAE_ml"], "n": metrics["n_items"]}

    return {
        "method": method,
        "folds": int(folds),
        "settings": dict(settings),
        "per_photo": figures(predictions),
        "per_item": figures(per_item),
        "per_fold_MAPE_pct": [figures(part)["MAPE_pct"] for _, part in predictions.groupby("fold", sort=True)],
    }


def cv_summary_line(summary: Mapping) -> str:
    """A :func:`cv_summary` in one log line."""
    return (
        f"{summary['method']}: {summary['folds']}-fold CV on {summary['per_item']['n']} training items: MAPE "
        f"{summary['per_photo']['MAPE_pct']:.1f}% per photo, {summary['per_item']['MAPE_pct']:.1f}% per item"
    )


#: Columns of results/cv_summary.csv, one row per method.
CV_TABLE_COLUMNS: tuple[str, ...] = (
    "method", "folds", "photos", "items", "MAPE_pct_per_photo", "MAPE_pct_per_item", "MAE_ml_per_photo",
    "MAE_ml_per_item", "fold_MAPE_pct_min", "fold_MAPE_pct_max",
)


def cv_table(summaries: Sequence[Mapping]) -> pd.DataFrame:
    """The :func:`cv_summary` figures of several methods side by side, best per-photo MAPE first."""
    rows = [
        {
            "method": s["method"],
            "folds": s["folds"],
            "photos": s["per_photo"]["n"],
            "items": s["per_item"]["n"],
            "MAPE_pct_per_photo": s["per_photo"]["MAPE_pct"],
            "MAPE_pct_per_item": s["per_item"]["MAPE_pct"],
            "MAE_ml_per_photo": s["per_photo"]["MAE_ml"],
            "MAE_ml_per_item": s["per_item"]["MAE_ml"],
            "fold_MAPE_pct_min": min(s["per_fold_MAPE_pct"]),
            "fold_MAPE_pct_max": max(s["per_fold_MAPE_pct"]),
        }
        for s in summaries
    ]
    table = pd.DataFrame(rows, columns=list(CV_TABLE_COLUMNS))
    return table.sort_values(["MAPE_pct_per_photo", "method"], kind="stable").reset_index(drop=True)
