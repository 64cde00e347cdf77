"""Photo -> foreground mask, as a small registry of segmenters.

``segment(name, photo_path, ...)`` returns a boolean (H, W) mask at the photo's
resolution, already checked by :func:`validate_mask`.

- ``provided``: the given mask file (grey or RGB, any value > 0 is foreground),
  or else the photo's alpha channel.
- ``alpha``: the photo's alpha channel only.
- ``grabcut``: OpenCV GrabCut; needs no weights. Given a food box it starts from
  that box (outside: sure background, inside: probable food). Without one it finds
  the plate (a wide, bright, uniformly coloured ellipse), takes what differs from
  the plate on or over it as the food, and starts from that.
- ``sam``: Segment Anything from a local checkpoint (``params["checkpoint"]``),
  prompted with the food box, else with the box around GrabCut's unprompted food.

All learned/iterative segmenters keep the largest connected component and fill
its holes, since a plate of food is photographed as one blob.
"""

from __future__ import annotations

import os
from dataclasses import fields, replace
from pathlib import Path
from typing import Any, Callable, Mapping, Sequence

import numpy as np
from PIL import Image

from ..errors import ConfigError, InputError
from ..io import load_image
from .boxes import Box
from .config import DEFAULT_SEGMENT_CONFIG, SegmentConfig
from .masks import load_mask, save_mask, validate_mask

Log = Callable[[str], None]
Segmenter = Callable[[Path, "Path | None", "Box | None", SegmentConfig, dict], np.ndarray]


def _config_from(params: dict[str, Any] | None) -> tuple[SegmentConfig, dict[str, Any]]:
    """Split ``params`` into SegmentConfig overrides and backend-specific extras."""
    params = dict(params or {})
    names = {f.name for f in fields(SegmentConfig)}
    overrides = {k: params.pop(k) for k in list(params) if k in names}
    return replace(DEFAULT_SEGMENT_CONFIG, **overrides), params


def _photo_alpha(photo_path: Path) -> np.ndarray:
    load_image(photo_path)  # decodes, or raises an InputError naming the photo
    with Image.open(photo_path) as image:
        has_alpha = "A" in image.getbands() or "transparency" in image.info
    if not has_alpha:
        raise InputError(
            f"photo {photo_path} has no alpha channel and no mask file was given; "
            "give a mask, or use segmenter 'grabcut' or 'sam'",
            path=photo_path,
        )
    return load_image(photo_path, mode="RGBA")[..., 3] > 0


def _segment_provided(
    photo_path: Path, mask_path: Path | None, box: Box | None, config: SegmentConfig, extra: dict
) -> np.ndarray:
    if mask_path is None:
        return _photo_alpha(photo_path)
    mask = load_mask(mask_path)
    photo_shape = load_image(photo_path).shape[:2]
    if mask.shape != photo_shape:
        raise InputError(
            f"mask {mask_path} is {mask.shape[1]}x{mask.shape[0]} px but photo {photo_path} "
            f"is {photo_shape[1]}x{photo_shape[0]} px",
            path=mask_path,
        )
    return mask


def _segment_alpha(
    photo_path: Path, mask_path: Path | None, box: Box | None, config: SegmentConfig, extra: dict
) -> np.ndarray:
    return _photo_alpha(photo_path)


def _image_segmenters():
    """The GrabCut and SAM modules, imported when one runs: cv2 and scipy (~0.45 s), which given
    masks and alpha never need."""
    from . import grabcut, sam

    return grabcut, sam


def _segment_grabcut(
    photo_path: Path, mask_path: Path | None, box: Box | None, config: SegmentConfig, extra: dict
) -> np.ndarray:
    return _image_segmenters()[0].segment_grabcut(photo_path, box, config, extra.get("choose_plate"))


def _segment_sam(
    photo_path: Path, mask_path: Path | None, box: Box | None, config: SegmentConfig, extra: dict
) -> np.ndarray:
    return _image_segmenters()[1].segment_sam(photo_path, box, config, extra.get("checkpoint"))


_SEGMENTERS: dict[str, Segmenter] = {
    "provided": _segment_provided,
    "alpha": _segment_alpha,
    "grabcut": _segment_grabcut,
    "sam": _segment_sam,
}


def available_segmenters() -> list[str]:
    """Names accepted by :func:`segment`."""
    return sorted(_SEGMENTERS)


def segment(
    name: str,
    photo_path: str | os.PathLike,
    *,
    provided_mask: str | os.PathLike | None = None,
    params: dict[str, Any] | None = None,
    box: Box | None = None,
) -> np.ndarray:
    """Foreground mask (bool, H x W at the photo's size) of ``photo_path`` by segmenter ``name``.

    ``params`` may override any :class:`SegmentConfig` field and carry backend extras
    (``checkpoint`` for ``sam``; ``choose_plate`` for ``grabcut`` without a box, the plate
    chooser of :func:`.grabcut.segment_grabcut`). ``box`` is the food box (x0, y0, x1, y1) in photo pixels:
    the prompt of ``grabcut`` and ``sam``; the other segmenters ignore it.
    """
    if name not in _SEGMENTERS:
        raise ConfigError(f"unknown segmenter {name!r}; available: {available_segmenters()}")
    config, extra = _config_from(params)
    photo_path = Path(photo_path)
    mask_path = None if provided_mask is None else Path(provided_mask)
    mask = _SEGMENTERS[name](photo_path, mask_path, box, config, extra)
    source = mask_path if (name == "provided" and mask_path is not None) else photo_path
    try:
        return validate_mask(mask, source, config)
    except InputError as exc:
        if box is None or name not in ("grabcut", "sam"):
            raise
        raise InputError(f"{exc.message} (segmenter {name!r} prompted by the food box {box})", path=exc.path) from exc


def segment_to_file(
    name: str,
    photo_path: str | os.PathLike,
    out_mask: str | os.PathLike,
    *,
    provided_mask: str | os.PathLike | None = None,
    params: dict[str, Any] | None = None,
    item: str | None = None,
    frame: str | None = None,
    box: Box | None = None,
) -> dict[str, Any]:
    """Segment and save the mask PNG; return {foreground_fraction, height, width}. Errors name item/frame."""
    try:
        mask = segment(name, photo_path, provided_mask=provided_mask, params=params, box=box)
    except InputError as exc:
        raise exc.for_item(item, frame) from exc
    save_mask(mask, out_mask)
    return {"foreground_fraction": float(mask.mean()), "height": mask.shape[0], "width": mask.shape[1]}




# --------------------------------------------------------------------------- per-item jobs


def segment_frames(
    method: str,
    item_id: str,
    frame_ids: Sequence[str],
    photo_paths: Sequence[str],
    provided_mask_paths: Sequence[str],
    out_paths: Sequence[str],
    params: Mapping,
    log: Log = print,
    boxes: Sequence[tuple[int, int, int, int] | None] | None = None,
) -> None:
    """Write the food mask of every frame of one item; errors name the item, frame and file.

    ``boxes``: a food box per frame (photo pixels) or None; grabcut and sam take it as their prompt.
    ``params["choose_plate"]``, where set, picks the plate for grabcut without a box.
    """
    extra = {"checkpoint": params["sam_checkpoint"]} if params.get("sam_checkpoint") else {}
    if params.get("choose_plate") is not None:
        extra["choose_plate"] = params["choose_plate"]
    boxes = list(boxes) if boxes is not None else [None] * len(frame_ids)
    for frame, photo, provided, out, box in zip(frame_ids, photo_paths, provided_mask_paths, out_paths, boxes, strict=True):
        prompt = box if method in ("grabcut", "sam") else None
        stats = segment_to_file(
            method,
            photo,
            out,
            provided_mask=provided if method == "provided" else None,
            params=extra,
            item=item_id,
            frame=frame,
            box=prompt,
        )
        how = f" (prompted by the food box {prompt})" if prompt else ""
        log(f"{item_id}/{frame}: mask covers {100 * stats['foreground_fraction']:.1f}% of the photo{how}")
