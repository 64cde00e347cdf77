"""Food and reference boxes: their "x0,y0,x1,y1" text (photo pixels), its checks and its scaling."""

from __future__ import annotations

import math
from typing import Sequence

import numpy as np

from ..errors import InputError
from ..io import read_json
from ..user_inputs import text_lines

Box = tuple[int, int, int, int]  # (x0, y0, x1, y1), inclusive photo pixels


def parse_box(text: str | None) -> Box | None:
    """A food box from its "x0,y0,x1,y1" text (pixels); None for an empty text.

    Numbers may be decimals (they are rounded); anything else is refused with the text.
    """
    if text is None or not str(text).strip():
        return None
    parts = str(text).replace(" ", "").split(",")
    try:
        values = [float(part) for part in parts]
    except ValueError:
        values = []
    if len(values) != 4 or not all(np.isfinite(values)):
        raise InputError(f"food box {text!r} is not four numbers 'x0,y0,x1,y1' (pixels)")
    x0, y0, x1, y1 = (int(round(v)) for v in values)
    return x0, y0, x1, y1


def box_text(values: Sequence[float]) -> str:
    """A box as the frame tables carry it: ``"x0,y0,x1,y1"`` in whole pixels."""
    return ",".join(str(int(round(float(v)))) for v in values)


def checked_box(text: str, where, item: str | None, column: str) -> str:
    """A user's ``x0,y0,x1,y1`` box in pixels, normalized; "" is no box; a malformed or empty box is an error."""
    text = str(text).strip()
    if not text:
        return ""
    try:
        values = [float(v) for v in text.split(",")]
    except ValueError:
        values = []
    if len(values) != 4 or not all(math.isfinite(v) for v in values):
        raise InputError(f"{column} {text!r} in {where} is not four numbers x0,y0,x1,y1 (pixels)", path=where, item=item)
    x0, y0, x1, y1 = values
    if min(values) < 0 or x1 <= x0 or y1 <= y0:
        raise InputError(
            f"{column} {text!r} in {where} has no area or lies outside the photo (need 0 <= x0 < x1, 0 <= y0 < y1)",
            path=where,
            item=item,
        )
    return box_text(values)


def scaled_box(box: Box, original_size: Sequence[int], photo_size: Sequence[int]) -> Box:
    """A box in a user's original photo (pixels), in the prepared photo's pixels, which may be
    downscaled (sizes are width, height)."""
    factor = photo_size[0] / original_size[0]
    return tuple(int(round(v * factor)) for v in box)


def frame_boxes(meta_path: str | None, frame_ids: Sequence[str]) -> list[tuple[int, int, int, int] | None]:
    """Each frame's food box from an item's meta.json (None where the dataset gives none)."""
    if not meta_path:
        return [None] * len(frame_ids)
    by_frame = {f["frame_id"]: f for f in read_json(meta_path).get("frames", [])}
    return [parse_box(str(by_frame.get(frame, {}).get("food_box") or "")) for frame in frame_ids]


def boxes_from_file(box_path: str | None, original_size: Sequence[int], photo_size: Sequence[int]) -> list:
    """A user's food boxes ``<name>.box.txt``, one food per line ("x0,y0,x1,y1" in the original
    photo's pixels), in the prepared photo's pixels (which may be downscaled); [] without a file."""
    if not box_path:
        return []
    boxes = []
    for number, line in text_lines(box_path):
        try:
            boxes.append(scaled_box(parse_box(line), original_size, photo_size))
        except (InputError, ValueError) as exc:
            raise InputError(f"box file {box_path}, line {number}: {exc}", path=box_path) from None
    if not boxes:
        raise InputError(f"box file {box_path} is empty; write x0,y0,x1,y1 in pixels of the photo, one food per line", path=box_path)
    return boxes
