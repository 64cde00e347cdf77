"""The food's extent in metres, scaled by a reference object of known size in the photo (a coin).

Per photo (the coin baselines' inputs) and per item from its top and side photos together
(coin_two_view's, and pairwise_two_view's cues beside a photo's own).
"""

from __future__ import annotations

import math
from collections.abc import Mapping

import numpy as np
import pandas as pd

from .errors import InputError
from .io import cell_text, load_image
from .references import binary_mask, box_measure_px
from .segment.boxes import parse_box

#: The extent's logs, which the coin ridges regress on.
REFERENCE_FEATURES: tuple[str, ...] = ("log_sqrt_area_m", "log_box_w_m", "log_box_h_m")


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
        name, box_text = cell_text(frame.get("ref_object")), cell_text(frame.get("ref_box"))
        size = float(frame.get("ref_size_m", float("nan")) or float("nan"))
        usable = bool(name and box_text and math.isfinite(size)) and (kinds is None or kinds.get(name) == kind)
        if not usable:
            rows.append({"m_per_px": float("nan")})
            continue
        box = parse_box(box_text)
        if key not in mask_paths:
            raise InputError("no food mask for this frame (is it in the workflow's inputs?)", item=key[0], frame=key[1])
        food = binary_mask(load_image(mask_paths[key], mode="L"))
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


def view_of(frames: pd.DataFrame) -> pd.Series:
    """Each frame's view (top, side, oblique; "" where the sheet names none)."""
    if "view" not in frames:
        return pd.Series("", index=frames.index)
    return frames["view"].map(cell_text)


#: The two views that coin_two_view reads together: the top gives the food's area, the side its height.
TWO_VIEWS: tuple[str, str] = ("top", "side")
#: pairwise_two_view's cues beside a photo's own: its item's coin-scaled food extent from the top
#: and from the side (per view, 1 when some photo in it shows the reference, then REFERENCE_FEATURES).
TWO_VIEW_CUE_NAMES: tuple[str, ...] = tuple(f"{view}_{name}" for view in TWO_VIEWS for name in ("shown", *REFERENCE_FEATURES))


def view_means(rows: pd.DataFrame) -> pd.DataFrame:
    """Per item, the mean REFERENCE_FEATURES of its top photos and of its side photos that show
    the reference (NaN for a view without one), one column per (feature, view)."""
    rows = rows[rows.view.isin(TWO_VIEWS) & rows[REFERENCE_FEATURES[0]].notna()]
    table = rows.groupby(["item_id", "view"])[list(REFERENCE_FEATURES)].mean().unstack("view")
    return table.reindex(columns=pd.MultiIndex.from_product([REFERENCE_FEATURES, TWO_VIEWS]))


def two_view_table(rows: pd.DataFrame) -> pd.DataFrame:
    """:func:`view_means` of the items that have both views."""
    return view_means(rows).dropna()


def two_view_cues(frames: pd.DataFrame, mask_paths: Mapping[tuple[str, str], str]) -> np.ndarray:
    """float32 (len(frames), len(TWO_VIEW_CUE_NAMES)): each frame's item seen from the top and
    from the side, scaled by any reference object of known size (0 for a view the item lacks).

    Every photo of an item gets the same row: the item's other photos are inputs, as in
    coin_two_view, so the method reading these is not a single-photo method.
    """
    extents = reference_scaled_extents(frames, mask_paths)
    rows = pd.concat([frames.item_id.astype(str), view_of(frames).rename("view"), extents], axis=1)
    return view_cues(view_means(rows).reindex(frames.item_id.astype(str)))


def view_cues(table: pd.DataFrame) -> np.ndarray:
    """float32 (len(table), len(TWO_VIEW_CUE_NAMES)) from a :func:`view_means` table: per view, 1
    where it has the extent and the extent itself (0 and 0 where not)."""
    blocks = []
    for view in TWO_VIEWS:
        values = table.xs(view, axis=1, level=1)[list(REFERENCE_FEATURES)].to_numpy(dtype=float)
        shown = np.isfinite(values).all(axis=1)[:, None]
        blocks += [shown.astype(float), np.where(shown, values, 0.0)]
    return np.hstack(blocks).astype(np.float32)
