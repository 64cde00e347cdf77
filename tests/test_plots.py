"""Every plot writes a valid, non-trivial PNG atomically."""

from __future__ import annotations

import matplotlib.pyplot as plt
import numpy as np
import pandas as pd
import pytest
from PIL import Image

from realscale import plots
from realscale.errors import InputError
from realscale.io import save_image
from realscale.plots import (
    contact_sheet_best_worst,
    plot_error_vs_plate,
    plot_est_vs_gt,
    plot_loss_curves,
    plot_size_buckets,
)

PNG_MAGIC = b"\x89PNG\r\n\x1a\n"


def _predictions(scale: float, seed: int) -> pd.DataFrame:
    rng = np.random.default_rng(seed)
    gt = np.array([8.0, 20.0, 45.0, 60.0, 120.0, 250.0, 310.0, 700.0])
    est = gt * scale * np.exp(rng.normal(0.0, 0.3, gt.size))
    return pd.DataFrame(
        {
            "item_id": [f"i{k}" for k in range(gt.size)],
            "frame_id": "f0",
            "category": "rice",
            "V_est_ml": est,
            "gt_volume_ml": gt,
            "headline": True,
        }
    )


def _methods():
    return {"pairwise": _predictions(1.0, 0), "plate_prior_nominal": _predictions(1.4, 1)}


def _assert_png(path, min_side=100):
    assert path.read_bytes()[:8] == PNG_MAGIC
    with Image.open(path) as image:
        image.verify()
    with Image.open(path) as image:
        assert min(image.size) >= min_side
        pixels = np.asarray(image.convert("L"))
    assert pixels.std() > 5  # something was drawn
    assert [p.name for p in path.parent.iterdir() if p.name.startswith(".")] == []  # no temp left


def test_est_vs_gt_and_size_buckets(tmp_path):
    plot_est_vs_gt(_methods(), tmp_path / "a" / "est_vs_gt.png")
    _assert_png(tmp_path / "a" / "est_vs_gt.png")
    plot_size_buckets(_methods(), tmp_path / "b" / "buckets.png")
    _assert_png(tmp_path / "b" / "buckets.png")
    plot_est_vs_gt(
        {"only_nan": _predictions(1.0, 0).assign(V_est_ml=np.nan)}, tmp_path / "c" / "nan.png"
    )
    _assert_png(tmp_path / "c" / "nan.png")


def test_loss_curves(tmp_path):
    history = pd.DataFrame(
        {
            "epoch": range(1, 11),
            "train_loss": np.linspace(1, 0.2, 10),
            "val_loss": np.linspace(1.1, 0.3, 10),
        }
    )
    plot_loss_curves({"pairwise": history, "image_only": history * 1.2}, tmp_path / "loss.png")
    _assert_png(tmp_path / "loss.png")
    with pytest.raises(InputError, match="no loss column"):
        plot_loss_curves({"bad": history[["epoch"]]}, tmp_path / "bad.png")
    assert not (tmp_path / "bad.png").exists()


def test_contact_sheet(tmp_path):
    preds = _predictions(1.0, 0)
    rng = np.random.default_rng(0)
    photos, renders = {}, {}
    for item in preds["item_id"]:
        photos[item] = tmp_path / "in" / f"{item}.png"
        renders[(item, "f0")] = tmp_path / "in" / f"{item}_renders.png"
        save_image(photos[item], rng.integers(0, 255, (64, 80, 3), dtype=np.uint8))
        save_image(renders[(item, "f0")], rng.integers(0, 255, (64, 160, 3), dtype=np.uint8))
    del photos["i3"]  # a missing photo is shown as missing, not a crash
    out = tmp_path / "sheet" / "best_worst.png"
    contact_sheet_best_worst(preds, photos, renders, out, k=2)
    _assert_png(out, min_side=300)
    with Image.open(out) as image:
        assert image.size[1] > image.size[0]  # four rows of panels


def test_error_vs_plate(tmp_path):
    methods = _methods()
    frames = pd.DataFrame(
        {
            "item_id": [f"i{k}" for k in range(8)],
            "frame_id": "f0",
            "plate_diameter_m": np.linspace(0.18, 0.32, 8),
        }
    )
    plot_error_vs_plate(methods, frames, tmp_path / "plate.png")
    _assert_png(tmp_path / "plate.png")
    plot_error_vs_plate(methods, frames.assign(plate_diameter_m=np.nan), tmp_path / "none.png")
    _assert_png(tmp_path / "none.png", min_side=50)


def _figure_of(monkeypatch, plot, *args):
    """The figure ``plot`` would save, drawn (so its tick labels are laid out)."""
    figures = []
    monkeypatch.setattr(plots, "_save", lambda fig, png, config: figures.append(fig))
    plot(*args, "never_written.png")
    (fig,) = figures
    fig.canvas.draw()
    return fig


def _assert_plain_log_labels(fig):
    """Every log axis: at least two labels, all plain numbers ("20", "0.5"), none overlapping."""
    renderer = fig.canvas.get_renderer()
    checked = 0
    for axes in fig.axes:
        if not axes.get_visible():
            continue
        for axis, scale in ((axes.xaxis, axes.get_xscale()), (axes.yaxis, axes.get_yscale())):
            if scale not in ("log", "symlog"):
                continue
            low, high = sorted(axis.get_view_interval())
            ticks = zip(
                [*axis.get_majorticklocs(), *axis.get_minorticklocs()],
                [*axis.get_majorticklabels(), *axis.get_minorticklabels()],
            )
            labels = [label for loc, label in ticks if label.get_text() and low <= loc <= high]
            texts = [t.get_text() for t in labels]
            assert len(labels) >= 2, texts
            for text in texts:
                float(text.replace("\N{MINUS SIGN}", "-"))  # no "2×10¹" or mathtext
            boxes = [t.get_window_extent(renderer) for t in labels]
            for i, box in enumerate(boxes):
                assert not any(box.overlaps(other) for other in boxes[i + 1 :]), texts
            checked += 1
    plt.close(fig)
    return checked


@pytest.mark.parametrize("low, high", [(8.0, 700.0), (20.0, 60.0), (30.0, 45.0), (0.5, 30000.0)])
def test_log_axes_label_plain_numbers_without_overlap(monkeypatch, low, high):
    """Matplotlib's default labels minor ticks on spans under a few decades, and they overlap."""
    gt = np.geomspace(low, high, 6)
    narrow = _predictions(1.0, 0).iloc[:6].assign(gt_volume_ml=gt, V_est_ml=gt * np.linspace(0.9, 1.2, 6))
    methods = {"pairwise": narrow, "plate_prior_nominal": _predictions(1.4, 1)}
    assert _assert_plain_log_labels(_figure_of(monkeypatch, plot_est_vs_gt, {"narrow": narrow})) == 2
    assert _assert_plain_log_labels(_figure_of(monkeypatch, plot_est_vs_gt, methods)) == 4
    assert _assert_plain_log_labels(_figure_of(monkeypatch, plot_size_buckets, methods)) == 1


def test_loss_and_plate_axes_label_plain_numbers(monkeypatch):
    history = pd.DataFrame({"epoch": range(1, 11), "train_loss": np.linspace(0.6, 0.3, 10)})
    assert _assert_plain_log_labels(_figure_of(monkeypatch, plot_loss_curves, {"pairwise": history})) == 1
    frames = pd.DataFrame(
        {"item_id": [f"i{k}" for k in range(8)], "frame_id": "f0", "plate_diameter_m": np.linspace(0.18, 0.32, 8)}
    )
    figure = _figure_of(monkeypatch, plot_error_vs_plate, _methods(), frames)
    assert _assert_plain_log_labels(figure) == 1
