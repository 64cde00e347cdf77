"""Evaluation figures (matplotlib Agg, PNG), each written atomically.

Predictions frames follow the predictions-CSV contract (``metrics.PREDICTION_COLUMNS``);
unless said otherwise only headline rows (one frame per test item) are plotted.
"""

from __future__ import annotations

import math
import os
from collections.abc import Mapping, Sequence
from dataclasses import dataclass
from pathlib import Path

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402
import numpy as np  # noqa: E402
from matplotlib import ticker  # noqa: E402
import pandas as pd  # noqa: E402

from .errors import InputError  # noqa: E402
from .evaluate import SIZE_BUCKET_ORDER, load_all_predictions, size_bucket, volume_metrics  # noqa: E402
from .io import atomic_path, load_image  # noqa: E402


@dataclass(frozen=True)
class PlotConfig:
    """Figure look shared by every plot."""

    dpi: int = 110
    panel_inches: float = 3.6
    max_columns: int = 4
    thumbnail_side_px: int = 384  # photos and renders are downsized on load for the contact sheet
    plate_bins: int = 6  # diameter bins for the running median in plot_error_vs_plate
    bucket_colours: tuple[tuple[str, str], ...] = (
        ("small", "#1b9e77"),
        ("medium", "#d95f02"),
        ("large", "#7570b3"),
    )


DEFAULT_PLOT = PlotConfig()


def _save(fig: plt.Figure, png: str | os.PathLike, config: PlotConfig) -> None:
    with atomic_path(png) as tmp:
        fig.savefig(tmp, format="png", dpi=config.dpi, bbox_inches="tight")
    plt.close(fig)


#: Mantissas tried for labelled ticks on a log axis, coarsest first.
LOG_TICK_STEPS = ((1.0,), (1.0, 2.0, 5.0), (1.0, 1.5, 2.0, 3.0, 5.0, 7.0))


def _plain_number(value: float, _position: int | None = None) -> str:
    return f"{value:g}"


def label_log_axis(axis: plt.Axes, which: str = "y", max_labels: int = 6) -> None:
    """Plain-number labels (10, 20, 50, 100 ...) on a log axis, minor ticks unlabelled.

    Matplotlib's default labels minor ticks too when the axis spans less than a few decades, and
    they overlap ("2x10^1 3x10^1 ..."). Call after the limits are final: the ticks are fixed.
    """
    target = axis.xaxis if which == "x" else axis.yaxis
    low, high = sorted(axis.get_xlim() if which == "x" else axis.get_ylim())
    decades = range(math.floor(math.log10(low)), math.ceil(math.log10(high)) + 1)
    ticks: list[float] = []
    for steps in LOG_TICK_STEPS:
        candidates = [step * 10.0**k for k in decades for step in steps]
        candidates = [t for t in candidates if low <= t <= high]
        if ticks and len(candidates) > max_labels:
            break
        ticks = candidates
        if len(ticks) >= 3:
            break
    ticks = ticks[:: math.ceil(len(ticks) / max_labels) or 1]  # many decades: every n-th
    if len(ticks) < 2:  # under a factor of ~2: evenly spaced plain ticks read best
        linear = ticker.MaxNLocator(nbins=3).tick_values(low, high)
        ticks = [t for t in linear if low <= t <= high and t > 0]
    target.set_major_locator(ticker.FixedLocator(ticks))
    target.set_major_formatter(ticker.FuncFormatter(_plain_number))
    target.set_minor_formatter(ticker.NullFormatter())


def _headline(frame: pd.DataFrame) -> pd.DataFrame:
    if "headline" not in frame.columns:
        return frame
    flags = frame["headline"].astype(str).str.strip().str.lower().isin(["true", "1", "1.0"])
    return frame[flags]


def _finite_positive(frame: pd.DataFrame, *cols: str) -> pd.DataFrame:
    keep = np.ones(len(frame), dtype=bool)
    for col in cols:
        values = frame[col].astype(float).to_numpy()
        keep &= np.isfinite(values) & (values > 0)
    return frame[keep]


def _grid(count: int, config: PlotConfig, sharey: bool = False) -> tuple[plt.Figure, np.ndarray]:
    columns = max(1, min(count, config.max_columns))
    rows = max(1, math.ceil(count / columns))
    fig, axes = plt.subplots(
        rows,
        columns,
        figsize=(config.panel_inches * columns, config.panel_inches * rows),
        squeeze=False,
        sharey=sharey,
    )
    for axis in axes.flat[count:]:
        axis.set_visible(False)
    return fig, axes


def _empty_figure(message: str) -> plt.Figure:
    fig, axis = plt.subplots(figsize=(4, 2))
    axis.axis("off")
    axis.text(0.5, 0.5, message, ha="center", va="center")
    return fig


def plot_est_vs_gt(
    pred_frames: Mapping[str, pd.DataFrame],
    png: str | os.PathLike,
    config: PlotConfig = DEFAULT_PLOT,
) -> None:
    """One log-log panel per method: estimated vs true volume (mL), y = x, a linear fit, MAPE in the title."""
    if not pred_frames:
        _save(_empty_figure("no methods to plot"), png, config)
        return
    colours = dict(config.bucket_colours)
    fig, axes = _grid(len(pred_frames), config)
    for axis, (method, frame) in zip(axes.flat, pred_frames.items()):
        _draw_est_vs_gt(axis, method, frame, colours)
    fig.tight_layout()
    _save(fig, png, config)


def _draw_est_vs_gt(axis: plt.Axes, method: str, frame: pd.DataFrame, colours: Mapping[str, str]) -> None:
    """One method's panel of :func:`plot_est_vs_gt`."""
    data = _finite_positive(_headline(frame), "V_est_ml", "gt_volume_ml")
    gt = data["gt_volume_ml"].astype(float).to_numpy()
    est = data["V_est_ml"].astype(float).to_numpy()
    if gt.size == 0:
        axis.set_title(f"{method}\n(no finite predictions)")
        return
    buckets = [size_bucket(v) for v in gt]
    for bucket in SIZE_BUCKET_ORDER:
        chosen = np.array([b == bucket for b in buckets])
        if chosen.any():
            axis.scatter(
                gt[chosen],
                est[chosen],
                s=16,
                alpha=0.75,
                color=colours.get(bucket),
                label=bucket,
            )
    low = min(gt.min(), est.min()) / 1.5
    high = max(gt.max(), est.max()) * 1.5
    line = np.geomspace(low, high, 100)
    axis.plot(line, line, color="black", linewidth=1, label="y = x")
    if gt.size >= 2 and np.ptp(gt) > 0:
        slope, intercept = np.polyfit(gt, est, 1)
        fitted = slope * line + intercept
        shown = fitted > 0
        axis.plot(
            line[shown],
            fitted[shown],
            "--",
            color="grey",
            linewidth=1,
            label=f"fit: {slope:.2f}x {intercept:+.0f}",
        )
    scores = volume_metrics(est, gt)
    axis.set_xscale("log")
    axis.set_yscale("log")
    axis.set_xlim(low, high)
    axis.set_ylim(low, high)
    axis.set_aspect("equal")
    label_log_axis(axis, "x")
    label_log_axis(axis, "y")
    axis.set_title(
        f"{method}\nMAPE {scores['MAPE_pct']:.1f}%  MAE {scores['MAE_ml']:.0f} mL  n={gt.size}"
    )
    axis.set_xlabel("true volume (mL)")
    axis.set_ylabel("estimated volume (mL)")
    axis.legend(fontsize=7, loc="upper left")
    axis.grid(True, which="major", alpha=0.3)


def plot_size_buckets(
    pred_frames: Mapping[str, pd.DataFrame],
    png: str | os.PathLike,
    config: PlotConfig = DEFAULT_PLOT,
) -> None:
    """Box plots of estimated / true volume per size bucket, one box per method, log y, 1.0 marked."""
    methods = list(pred_frames)
    fig, axis = plt.subplots(figsize=(max(6.0, 1.2 * len(methods) * len(SIZE_BUCKET_ORDER)), 4.2))
    width = 0.8 / max(1, len(methods))
    cmap = plt.get_cmap("tab10")
    drew_any = False
    for m_index, method in enumerate(methods):
        data = _finite_positive(_headline(pred_frames[method]), "V_est_ml", "gt_volume_ml")
        ratios = data["V_est_ml"].astype(float) / data["gt_volume_ml"].astype(float)
        buckets = data["gt_volume_ml"].astype(float).map(size_bucket)
        for b_index, bucket in enumerate(SIZE_BUCKET_ORDER):
            values = ratios[buckets == bucket].to_numpy()
            if values.size == 0:
                continue
            position = b_index + (m_index - (len(methods) - 1) / 2) * width
            parts = axis.boxplot(
                values,
                positions=[position],
                widths=width * 0.9,
                patch_artist=True,
                showfliers=True,
                manage_ticks=False,
                medianprops={"color": "black"},
            )
            for box in parts["boxes"]:
                box.set_facecolor(cmap(m_index % 10))
                box.set_alpha(0.7)
            drew_any = True
    for m_index, method in enumerate(methods):
        axis.plot([], [], "s", color=cmap(m_index % 10), label=method)
    axis.axhline(1.0, color="black", linewidth=1)
    if drew_any:
        axis.set_yscale("log")
        label_log_axis(axis, "y")
    axis.set_xticks(range(len(SIZE_BUCKET_ORDER)))
    axis.set_xticklabels(["small\n(<50 mL)", "medium\n(50-300 mL)", "large\n(>300 mL)"])
    axis.set_ylabel("estimated / true volume")
    axis.set_title("Volume ratio by size bucket (1 = exact)")
    if methods:
        axis.legend(fontsize=8, loc="best")
    axis.grid(True, axis="y", alpha=0.3)
    fig.tight_layout()
    _save(fig, png, config)


def plot_loss_curves(
    histories: Mapping[str, pd.DataFrame], png: str | os.PathLike, config: PlotConfig = DEFAULT_PLOT
) -> None:
    """Loss per epoch for each method: every column whose name contains 'loss', against 'epoch'."""
    fig, axis = plt.subplots(figsize=(6.5, 4.2))
    cmap = plt.get_cmap("tab10")
    positive = True
    for index, (method, history) in enumerate(histories.items()):
        loss_cols = [col for col in history.columns if "loss" in str(col)]
        if not loss_cols:
            raise InputError(
                f"training history of {method!r} has no loss column (columns: {list(history.columns)})"
            )
        epochs = (
            history["epoch"]
            if "epoch" in history.columns
            else pd.Series(range(1, len(history) + 1))
        )
        for style, col in zip(("-", "--", ":", "-."), loss_cols):
            values = history[col].astype(float)
            positive &= bool((values.dropna() > 0).all())
            axis.plot(epochs, values, style, color=cmap(index % 10), label=f"{method} {col}")
    if histories and positive:
        axis.set_yscale("log")
        label_log_axis(axis, "y")
    axis.set_xlabel("epoch")
    axis.set_ylabel("loss (normalised L1)")
    axis.set_title("Training curves")
    if histories:
        axis.legend(fontsize=8)
    axis.grid(True, alpha=0.3)
    fig.tight_layout()
    _save(fig, png, config)


def _lookup_path(paths: Mapping, item_id: str, frame_id: str):
    for key in ((item_id, frame_id), item_id):
        if key in paths:
            return paths[key]
    return None


def _show_image(axis, path, config: PlotConfig, title: str) -> None:
    axis.axis("off")
    axis.set_title(title, fontsize=8)
    if path is None:
        axis.text(0.5, 0.5, "missing", ha="center", va="center", transform=axis.transAxes)
        return
    axis.imshow(load_image(path, mode="RGB", max_side=config.thumbnail_side_px))


def contact_sheet_best_worst(
    pred_df: pd.DataFrame,
    photo_paths: Mapping,
    render_contact_paths: Mapping,
    png: str | os.PathLike,
    k: int = 4,
    config: PlotConfig = DEFAULT_PLOT,
) -> None:
    """Rows for the k best and k worst test items by absolute % error: photo, renders, and a volume bar.

    Path mappings are keyed by (item_id, frame_id) or by item_id.
    """
    data = _finite_positive(_headline(pred_df), "gt_volume_ml")
    data = data[np.isfinite(data["V_est_ml"].astype(float))].copy()
    if data.empty:
        _save(_empty_figure("no finite headline predictions"), png, config)
        return
    data["ape_pct"] = 100.0 * (data["V_est_ml"] - data["gt_volume_ml"]).abs() / data["gt_volume_ml"]
    ranked = data.sort_values(["ape_pct", "item_id"], kind="mergesort")
    best = ranked.head(k)
    worst = ranked.drop(best.index).tail(k).iloc[::-1]
    chosen = [("best", row) for _, row in best.iterrows()] + [
        ("worst", row) for _, row in worst.iterrows()
    ]
    fig, axes = plt.subplots(
        len(chosen),
        3,
        figsize=(9.5, 2.6 * len(chosen)),
        squeeze=False,
        gridspec_kw={"width_ratios": [1, 1.6, 0.9]},
    )
    for (label, row), (photo_ax, render_ax, bar_ax) in zip(chosen, axes):
        item_id, frame_id = str(row["item_id"]), str(row["frame_id"])
        _show_image(
            photo_ax,
            _lookup_path(photo_paths, item_id, frame_id),
            config,
            f"{label}: {item_id} / {frame_id}",
        )
        _show_image(
            render_ax,
            _lookup_path(render_contact_paths, item_id, frame_id),
            config,
            "reconstruction renders",
        )
        values = [float(row["gt_volume_ml"]), float(row["V_est_ml"])]
        bar_ax.bar(
            ["true", "pred"], values, color=["#555555", "#1f78b4" if label == "best" else "#e31a1c"]
        )
        bar_ax.set_ylabel("mL", fontsize=8)
        bar_ax.set_title(
            f"{values[1]:.0f} vs {values[0]:.0f} mL\nerror {row['ape_pct']:.0f}%", fontsize=8
        )
        bar_ax.tick_params(labelsize=7)
    fig.suptitle(f"{len(best)} best and {len(worst)} worst test items by volume error", fontsize=10)
    fig.tight_layout()
    _save(fig, png, config)


def plot_error_vs_plate(
    pred_frames: Mapping[str, pd.DataFrame],
    frames_df: pd.DataFrame,
    png: str | os.PathLike,
    config: PlotConfig = DEFAULT_PLOT,
) -> None:
    """Absolute % error vs the photo's true plate diameter (cm), scatter plus binned median per method.

    Shows where a nominal plate size breaks down (plates far from the nominal) and where the
    learned methods win; frames without a plate diameter are left out.
    """
    joined = _join_plate_errors(pred_frames, frames_df)
    if not joined:
        _save(_empty_figure("no predictions with a known plate diameter"), png, config)
        return
    all_cm = np.concatenate(
        [100.0 * d["plate_diameter_m"].astype(float).to_numpy() for d in joined.values()]
    )
    edges = np.linspace(all_cm.min(), all_cm.max(), config.plate_bins + 1)
    if np.ptp(edges) == 0:
        edges = np.array([all_cm.min() - 0.5, all_cm.max() + 0.5])
    centres = 0.5 * (edges[:-1] + edges[1:])
    fig, axis = plt.subplots(figsize=(7.0, 4.5))
    cmap = plt.get_cmap("tab10")
    for index, (method, data) in enumerate(joined.items()):
        colour = cmap(index % 10)
        diameter_cm = 100.0 * data["plate_diameter_m"].astype(float).to_numpy()
        ape = data["ape_pct"].to_numpy()
        axis.scatter(diameter_cm, ape, s=10, alpha=0.35, color=colour)
        which = np.clip(np.digitize(diameter_cm, edges[1:-1]), 0, len(centres) - 1)
        medians = [
            np.median(ape[which == b]) if np.any(which == b) else np.nan
            for b in range(len(centres))
        ]
        axis.plot(
            centres, medians, "-o", color=colour, label=f"{method} (median {np.median(ape):.0f}%)"
        )
    axis.set_xlabel("true plate diameter (cm)")
    axis.set_ylabel("absolute % error of volume")
    axis.set_yscale("symlog", linthresh=10.0)
    axis.yaxis.set_major_formatter(ticker.FuncFormatter(_plain_number))
    axis.set_title("Where each method wins as plate size varies (lower is better)")
    axis.legend(fontsize=8)
    axis.grid(True, alpha=0.3)
    fig.tight_layout()
    _save(fig, png, config)


def _join_plate_errors(
    pred_frames: Mapping[str, pd.DataFrame], frames_df: pd.DataFrame
) -> dict[str, pd.DataFrame]:
    """Per method, its headline rows joined to their frame's plate_diameter_m, with ape_pct added:
    only rows whose plate diameter and estimate are finite, only methods left with a row."""
    plates = frames_df[["item_id", "frame_id", "plate_diameter_m"]].copy()
    plates["item_id"] = plates["item_id"].astype(str)
    plates["frame_id"] = plates["frame_id"].astype(str)
    joined = {}
    for method, frame in pred_frames.items():
        data = _finite_positive(_headline(frame), "gt_volume_ml").copy()
        data["item_id"] = data["item_id"].astype(str)
        data["frame_id"] = data["frame_id"].astype(str)
        data = data.merge(plates, on=["item_id", "frame_id"], how="inner")
        data = data[
            np.isfinite(data["plate_diameter_m"].astype(float))
            & np.isfinite(data["V_est_ml"].astype(float))
        ]
        if not data.empty:
            data["ape_pct"] = (
                100.0 * (data["V_est_ml"] - data["gt_volume_ml"]).abs() / data["gt_volume_ml"]
            )
            joined[method] = data
    return joined


# --------------------------------------------------------------------------- the plots job


def make_plots(
    frames_csv: str,
    prediction_paths: Sequence[str],
    train_log_paths: Sequence[str],
    photo_paths: Mapping[str, str],
    contact_paths: Mapping[str, str],
    outputs: Mapping[str, str],
    main_encoder: str,
    main_recon: str,
) -> None:
    """Every figure of the report, from the predictions and training logs."""
    predictions = load_all_predictions(prediction_paths)
    main = predictions[(predictions.encoder == "") | ((predictions.encoder == main_encoder) & (predictions.recon == main_recon))]
    by_method = {method: rows for method, rows in main.groupby("method", sort=False)}
    frames = pd.read_csv(frames_csv, dtype={"item_id": str, "frame_id": str})
    plot_est_vs_gt(by_method, outputs["est_vs_gt"])
    plot_size_buckets(by_method, outputs["size_buckets"])
    histories = {Path(p).parent.name: pd.read_csv(p) for p in train_log_paths}
    plot_loss_curves(histories, outputs["loss_curves"])
    plate_methods = ("plate_prior_nominal", "plate_prior_true", "pairwise", "pairwise_geom")
    plot_error_vs_plate({m: by_method[m] for m in plate_methods if m in by_method}, frames, outputs["plate"])
    best_method = "pairwise" if "pairwise" in by_method else next(iter(by_method))
    contact_sheet_best_worst(by_method[best_method], photo_paths, contact_paths, outputs["best_worst"])
