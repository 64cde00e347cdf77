"""The estimate's one-page picture: the photo with what was found, renders of the real-scale mesh
with a ruler, and the numbers."""

from __future__ import annotations

import math
import textwrap
from pathlib import Path
from typing import Mapping

import matplotlib

matplotlib.use("Agg")
import matplotlib.pyplot as plt  # noqa: E402  (after the backend is chosen)
import numpy as np  # noqa: E402

from ..io import atomic_path, load_image, read_json  # noqa: E402
from ..render import read_views  # noqa: E402
from ..segment.boxes import parse_box  # noqa: E402
from ..units import CM_PER_METRE, ML_PER_CUBIC_METRE  # noqa: E402


#: Characters a line of the side photo's note holds under its panel.
NOTE_WIDTH = 48


def estimate_figure(
    answer_json: str, photo_png: str, mask_png: str, render_dir: str, render_settings, out_png: str, n_views: int = 3,
    plate_png: str | None = None, side: tuple[str, str] | None = None,
) -> None:
    """One page: the photo with the mask outline (and the plate's, where one was found), the side
    photo with its own (``side``: its photo and mask, for a two-photo estimate), renders of the
    scaled mesh with a cm ruler, and the numbers."""
    answer = read_json(answer_json)
    photo = load_image(photo_png)
    mask = load_image(mask_png, mode="L") > 127
    views = read_views(render_dir)
    picks = [views[int(i)] for i in np.linspace(0, len(views) - 1, n_views).round()]
    # Canonical unit -> metres: the mesh was scaled by cbrt(v_hat / ML_PER_CUBIC_METRE).
    metres_per_unit = float(np.cbrt(answer["v_hat"] / ML_PER_CUBIC_METRE))
    frame_width_units = render_settings.camera_distance * render_settings.sensor_mm / render_settings.focal_mm
    frame_width_cm = CM_PER_METRE * frame_width_units * metres_per_unit

    panels = n_views + 1 + (side is not None)
    fig, axes = plt.subplots(1, panels, figsize=(3.2 * panels, 4.2))
    _draw_photo(axes[0], photo, mask, answer)
    if plate_png:
        _draw_plate(axes[0], load_image(plate_png, mode="L") > 127, answer.get("plate") or {})
    if side is not None:
        _draw_side_photo(axes[1], load_image(side[0]), load_image(side[1], mode="L") > 127, answer)
    for axis, view in zip(axes[1 + (side is not None):], picks):
        image = load_image(Path(render_dir) / view["file"])
        axis.imshow(image)
        width_px = image.shape[1]
        ruler_cm = _nice_ruler(frame_width_cm / 3)
        ruler_px = ruler_cm / frame_width_cm * width_px
        y = image.shape[0] * 0.92
        axis.plot([width_px * 0.06, width_px * 0.06 + ruler_px], [y, y], color="black", linewidth=3)
        axis.text(width_px * 0.06, y - image.shape[0] * 0.04, f"{ruler_cm:g} cm", fontsize=9)
        axis.set_title(f"elev {view['elevation_deg']:+.0f}°, az {view['azimuth_deg']:.0f}°", fontsize=9)
    for axis in axes:
        axis.axis("off")
    fig.suptitle(_title(answer), fontsize=11)
    fig.tight_layout()
    with atomic_path(out_png) as tmp:
        fig.savefig(tmp, format="png", dpi=100)
    plt.close(fig)


def _draw_photo(axis, photo: np.ndarray, mask: np.ndarray, answer: Mapping) -> None:
    """The photo with the mask outline and the boxes of what was found or given."""
    axis.imshow(photo)
    axis.contour(mask, levels=[0.5], colors="lime", linewidths=1.5)
    scale_object = answer.get("reference_object") or _cross_checked(answer, "top")
    if scale_object:  # what set the scale, and whether it was given or found
        score = f" {scale_object['score']:.2f}" if scale_object.get("score") is not None else ""
        _draw_scale_box(axis, scale_object["box"], f"{scale_object['name']} ({scale_object.get('source', 'given')}{score})")
        if scale_object.get("quad"):  # a found card's corners
            axis.add_patch(plt.Polygon(scale_object["quad"], closed=True, fill=False, edgecolor="orange", linewidth=1))
    elif answer.get("unchecked_disc"):  # a disc that may be the coin, which nothing could check
        disc = answer["unchecked_disc"]
        _draw_scale_box(axis, disc["box"], f"{disc['name']}? (unchecked {disc['score']:.2f})", linestyle="--")
    food = answer.get("food_found") or {}
    if food.get("box"):  # the food's box: found (with its score) or given
        x0, y0, x1, y1 = food["box"]
        axis.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor="lime", linewidth=1, linestyle="--"))
        score = f" {food['score']:.2f}" if food.get("score") is not None else ""
        axis.text(x0, y1 + 12, f"{answer['category'] or 'food'} ({food['source']}{score})", color="lime", fontsize=7)
    for other in answer.get("foods", [])[1:]:  # the photo's other foods, each estimated on its own
        if not other.get("box"):
            continue
        x0, y0, x1, y1 = other["box"]
        axis.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor="orange", linewidth=1, linestyle="--"))
        label = f"{other['category'] or 'food'} {other['volume_ml']:.0f} mL ({other['name']})"
        axis.text(x0, y1 + 12, label, color="orange", fontsize=7)
    axis.set_title("photo and mask")


def _draw_side_photo(axis, photo: np.ndarray, mask: np.ndarray, answer: Mapping) -> None:
    """The side photo with its mask outline and the coin it was scaled by: its own, or the disc
    cross-checked against the top photo's; the title says whether it was used, and the note
    under it why not."""
    axis.imshow(photo)
    if mask.any():
        axis.contour(mask, levels=[0.5], colors="lime", linewidths=1.5)
    record = answer.get("side_photo") or {}
    coin = record.get("reference_object") or _cross_checked(answer, "side")
    if coin:
        _draw_scale_box(axis, coin["box"], f"{coin['name']} ({coin.get('source', 'given')})")
    used = bool(record.get("used"))
    axis.set_title("side photo (used)" if used else "side photo (not used)")
    if not used:
        prefix = "the side photo is not used: "
        reason = next((w[len(prefix):] for w in answer.get("warnings", []) if w.startswith(prefix)), "")
        axis.text(0.0, -0.04, textwrap.fill(reason, NOTE_WIDTH), transform=axis.transAxes, fontsize=7, va="top")


def _draw_scale_box(axis, box: str, label: str, linestyle: str = "-") -> None:
    """The box of the object that set a photo's scale (dashed: one that may have), labelled above it."""
    x0, y0, x1, y1 = parse_box(box)
    axis.add_patch(plt.Rectangle((x0, y0), x1 - x0, y1 - y0, fill=False, edgecolor="yellow", linewidth=1.5, linestyle=linestyle))
    axis.text(x0, y0 - 4, label, color="yellow", fontsize=7)


def _cross_checked(answer: Mapping, view: str) -> dict | None:
    """The disc that scaled ``view``'s photo of a two-photo answer where it was only cross-checked
    against the other photo's coin (and the side photo was used), as a reference object's record."""
    record = answer.get("side_photo") or {}
    checked = record.get("cross_checked_coins") or {}
    if not record.get("used") or view not in checked.get("views", []):
        return None
    return {"name": checked.get("name", "coin"), "box": checked[view], "source": "cross-checked"}


def _draw_plate(axis, plate: np.ndarray, found: Mapping) -> None:
    """The found plate's ellipse, with its score."""
    if not plate.any():
        return
    axis.contour(plate, levels=[0.5], colors="cyan", linewidths=1, linestyles="dotted")
    rows, cols = np.nonzero(plate)
    score = f" {found['score']:.2f}" if found.get("score") is not None else ""
    axis.text(cols.min(), rows.max() + 12, f"plate (found{score})", color="cyan", fontsize=7)


def _title(answer: Mapping) -> str:
    """The volume, its interval, kcal and category, and the photo's total."""
    kcal = "kcal: n/a (" + answer["kcal_reason"] + ")" if answer["kcal"] is None else f"{answer['kcal']:.0f} kcal"
    source = answer.get("volume_source", "model")
    interval = answer.get("interval_ml")
    return (
        f"{answer['name']}: {answer['volume_ml']:.0f} mL"
        + (f" ({source})" if source != "model" else "")
        + (f" ({answer['interval_level']:.0%}: {interval[0]:.0f}-{interval[1]:.0f} mL)" if interval else " (no interval)")
        + f" · {kcal} · category {answer['category'] or 'unknown'}"
        + (f" ({answer['category_found']['source']})" if answer.get("category_found") else "")
        + _total_line(answer)
    )


def _total_line(answer: Mapping) -> str:
    """The figure's line on all the foods of the photo, where it shows several."""
    if "total" not in answer:
        return ""
    total = answer["total"]
    kcal = "" if total["kcal"] is None else f", {total['kcal']:.0f} kcal"
    return f"\nall {len(answer['foods'])} foods of the photo: {total['volume_ml']:.0f} mL{kcal}"


def _nice_ruler(length_cm: float) -> float:
    """A round ruler length (1, 2 or 5 x 10^k cm) no longer than ``length_cm``."""
    exponent = math.floor(math.log10(max(length_cm, 1e-6)))
    for step in (5, 2, 1):
        if step * 10**exponent <= length_cm:
            return step * 10**exponent
    return 10**exponent
