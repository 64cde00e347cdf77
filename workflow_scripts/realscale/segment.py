"""Photo -> foreground mask, as a small registry of segmenters.

``segment(name, photo_path, ...)`` returns a boolean (H, W) mask at the photo's
resolution, already checked by :func:`validate_mask`.

- ``provided``: the given mask file (grey or RGB, any value > 0 is foreground),
  or else the photo's alpha channel.
- ``alpha``: the photo's alpha channel only.
- ``grabcut``: OpenCV GrabCut seeded from the largest salient blob (colour far
  from the border colour), else from a centre box; needs no weights.
- ``sam``: Segment Anything from a local checkpoint (``params["checkpoint"]``),
  prompted with the same box as GrabCut.

All learned/iterative segmenters keep the largest connected component and fill
its holes, since a plate of food is photographed as one blob.
"""

from __future__ import annotations

import os
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, Callable

import numpy as np

from .errors import ConfigError, InputError
from .io import load_image, save_image


@dataclass(frozen=True)
class SegmentConfig:
    """Defaults shared by the segmenters (fractions are of the image area or side)."""

    min_foreground_fraction: float = 0.001  # below this the mask is "empty"
    max_foreground_fraction: float = 0.98  # above this the mask is "the whole image"
    max_side: int = 512  # photos are segmented at most this large (pixels), then upsampled
    centre_box_margin: float = 0.15  # centre box leaves this share of each side as background
    salient_box_padding: float = 0.1  # salient blob box grows by this share of its size
    border_width: float = 0.02  # this share of each side is sure background
    grabcut_iterations: int = 5
    seed: int = 0  # OpenCV's RNG seed for GrabCut's GMM initialisation
    sam_model_type: str = "vit_b"
    sam_device: str = "cpu"


DEFAULT_SEGMENT_CONFIG = SegmentConfig()

Segmenter = Callable[[Path, "Path | None", SegmentConfig, dict], np.ndarray]


def _config_from(params: dict[str, Any] | None) -> tuple[SegmentConfig, dict[str, Any]]:
    """Split ``params`` into SegmentConfig overrides and backend-specific extras."""
    params = dict(params or {})
    names = {f.name for f in fields(SegmentConfig)}
    overrides = {k: params.pop(k) for k in list(params) if k in names}
    return replace(DEFAULT_SEGMENT_CONFIG, **overrides), params


def load_mask(path: str | os.PathLike) -> np.ndarray:
    """Read a mask image (grey, RGB or RGBA colour channels); any value > 0 is foreground."""
    return load_image(path, mode="RGB").max(axis=2) > 0


def save_mask(mask: np.ndarray, path: str | os.PathLike) -> None:
    """Write a boolean mask as a uint8 0/255 PNG, atomically."""
    save_image(path, np.where(np.asarray(mask, bool), 255, 0).astype(np.uint8))


def validate_mask(
    mask: np.ndarray, path: str | os.PathLike | None, config: SegmentConfig = DEFAULT_SEGMENT_CONFIG
) -> np.ndarray:
    """Refuse an empty mask or one covering (almost) the whole image; return it as bool."""
    mask = np.asarray(mask, bool)
    if mask.ndim != 2 or mask.size == 0:
        raise InputError(f"mask from {path} is not a 2-D image (shape {mask.shape})", path=path)
    fraction = float(mask.mean())
    if fraction < config.min_foreground_fraction:
        raise InputError(
            f"mask from {path} is empty ({fraction:.2%} foreground, need at least "
            f"{config.min_foreground_fraction:.2%})",
            path=path,
        )
    if fraction > config.max_foreground_fraction:
        raise InputError(
            f"mask from {path} covers the whole image ({fraction:.2%} foreground, at most "
            f"{config.max_foreground_fraction:.2%} allowed)",
            path=path,
        )
    return mask


def largest_component_filled(mask: np.ndarray) -> np.ndarray:
    """The largest 8-connected foreground component, with its holes filled."""
    from scipy import ndimage

    labels, count = ndimage.label(mask, structure=np.ones((3, 3), bool))
    if count == 0:
        return np.zeros_like(mask, dtype=bool)
    sizes = np.bincount(labels.ravel())[1:]
    return ndimage.binary_fill_holes(labels == (int(np.argmax(sizes)) + 1))


def _photo_alpha(photo_path: Path) -> np.ndarray:
    from PIL import Image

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


def _segment_provided(photo_path: Path, mask_path: Path | None, config: SegmentConfig, extra: dict) -> np.ndarray:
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


def _segment_alpha(photo_path: Path, mask_path: Path | None, config: SegmentConfig, extra: dict) -> np.ndarray:
    return _photo_alpha(photo_path)


def _load_small(photo_path: Path, config: SegmentConfig) -> tuple[np.ndarray, tuple[int, int]]:
    """The photo downsized to at most ``max_side`` pixels, and its full (H, W)."""
    import cv2

    photo = load_image(photo_path, mode="RGB")
    full = photo.shape[:2]
    factor = config.max_side / max(full)
    if factor < 1:
        size = (max(1, round(full[1] * factor)), max(1, round(full[0] * factor)))
        photo = cv2.resize(photo, size, interpolation=cv2.INTER_AREA)
    return np.ascontiguousarray(photo), full


def _upsample(mask: np.ndarray, full: tuple[int, int]) -> np.ndarray:
    import cv2

    if mask.shape == full:
        return mask
    return cv2.resize(mask.astype(np.float32), (full[1], full[0]), interpolation=cv2.INTER_LINEAR) > 0.5


def prompt_box(photo: np.ndarray, config: SegmentConfig = DEFAULT_SEGMENT_CONFIG) -> tuple[int, int, int, int]:
    """(x0, y0, x1, y1) around the largest salient blob, else the centre box (pixels).

    Saliency is the Lab colour distance from the median border colour, Otsu-thresholded.
    """
    import cv2

    height, width = photo.shape[:2]
    lab = cv2.cvtColor(photo, cv2.COLOR_RGB2LAB).astype(np.float32)
    band = max(1, round(config.border_width * min(height, width)))
    border = np.concatenate(
        [
            lab[:band].reshape(-1, 3),
            lab[-band:].reshape(-1, 3),
            lab[:, :band].reshape(-1, 3),
            lab[:, -band:].reshape(-1, 3),
        ]
    )
    distance = np.linalg.norm(lab - np.median(border, axis=0), axis=2)
    distance = cv2.GaussianBlur(distance, (0, 0), sigmaX=max(1.0, 0.01 * max(height, width)))
    scaled = np.clip(distance / max(float(distance.max()), 1e-6) * 255, 0, 255).astype(np.uint8)
    _, salient = cv2.threshold(scaled, 0, 1, cv2.THRESH_BINARY + cv2.THRESH_OTSU)
    blob = largest_component_filled(salient.astype(bool))
    fraction = blob.mean()
    if config.min_foreground_fraction <= fraction <= config.max_foreground_fraction:
        ys, xs = np.nonzero(blob)
        pad_x = config.salient_box_padding * (xs.max() - xs.min() + 1)
        pad_y = config.salient_box_padding * (ys.max() - ys.min() + 1)
        x0, x1 = max(band, int(xs.min() - pad_x)), min(width - band - 1, int(xs.max() + pad_x))
        y0, y1 = max(band, int(ys.min() - pad_y)), min(height - band - 1, int(ys.max() + pad_y))
        if x1 > x0 and y1 > y0:
            return x0, y0, x1, y1
    margin_x, margin_y = int(config.centre_box_margin * width), int(config.centre_box_margin * height)
    return margin_x, margin_y, width - margin_x - 1, height - margin_y - 1


def _segment_grabcut(photo_path: Path, mask_path: Path | None, config: SegmentConfig, extra: dict) -> np.ndarray:
    import cv2

    photo, full = _load_small(photo_path, config)
    x0, y0, x1, y1 = prompt_box(photo, config)
    labels = np.full(photo.shape[:2], cv2.GC_BGD, np.uint8)
    labels[y0 : y1 + 1, x0 : x1 + 1] = cv2.GC_PR_FGD
    background_model = np.zeros((1, 65), np.float64)
    foreground_model = np.zeros((1, 65), np.float64)
    cv2.setRNGSeed(config.seed)  # GrabCut's k-means draws from OpenCV's global RNG
    bgr = cv2.cvtColor(photo, cv2.COLOR_RGB2BGR)
    try:
        cv2.grabCut(
            bgr, labels, None, background_model, foreground_model, config.grabcut_iterations, cv2.GC_INIT_WITH_MASK
        )
    except cv2.error as exc:
        raise InputError(f"GrabCut failed on photo {photo_path}: {exc}", path=photo_path) from exc
    foreground = (labels == cv2.GC_FGD) | (labels == cv2.GC_PR_FGD)
    return _upsample(largest_component_filled(foreground), full)


def _segment_sam(photo_path: Path, mask_path: Path | None, config: SegmentConfig, extra: dict) -> np.ndarray:
    checkpoint = extra.get("checkpoint")
    try:
        from segment_anything import SamPredictor, sam_model_registry
    except ImportError as exc:
        raise RuntimeError(
            "segmenter 'sam' needs the segment_anything package: "
            "pip install 'git+https://github.com/facebookresearch/segment-anything.git' "
            "(or pip install segment-anything), then set params.checkpoint to a local "
            "sam_vit_b_01ec64.pth / sam_vit_l_0b3195.pth / sam_vit_h_4b8939.pth file"
        ) from exc
    if not checkpoint:
        raise ConfigError(
            "segmenter 'sam' needs params.checkpoint: the path of a local SAM checkpoint "
            "(e.g. sam_vit_b_01ec64.pth) matching params.sam_model_type"
        )
    checkpoint = Path(checkpoint)
    if not checkpoint.is_file():
        raise InputError(
            f"SAM checkpoint {checkpoint} not found; download it once from the segment-anything "
            "release page and point params.checkpoint at it",
            path=checkpoint,
        )
    if config.sam_model_type not in sam_model_registry:
        raise ConfigError(f"sam_model_type {config.sam_model_type!r} not in {sorted(sam_model_registry)}")
    photo, full = _load_small(photo_path, config)
    model = sam_model_registry[config.sam_model_type](checkpoint=str(checkpoint)).to(config.sam_device)
    predictor = SamPredictor(model)
    predictor.set_image(photo)
    masks, scores, _ = predictor.predict(box=np.asarray(prompt_box(photo, config), float), multimask_output=True)
    best = np.asarray(masks[int(np.argmax(scores))], bool)
    return _upsample(largest_component_filled(best), full)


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
) -> np.ndarray:
    """Foreground mask (bool, H x W at the photo's size) of ``photo_path`` by segmenter ``name``.

    ``params`` may override any :class:`SegmentConfig` field and carry backend extras
    (``checkpoint`` for ``sam``).
    """
    if name not in _SEGMENTERS:
        raise ConfigError(f"unknown segmenter {name!r}; available: {available_segmenters()}")
    config, extra = _config_from(params)
    photo_path = Path(photo_path)
    mask_path = None if provided_mask is None else Path(provided_mask)
    mask = _SEGMENTERS[name](photo_path, mask_path, config, extra)
    source = mask_path if (name == "provided" and mask_path is not None) else photo_path
    return validate_mask(mask, source, config)


def segment_to_file(
    name: str,
    photo_path: str | os.PathLike,
    out_mask: str | os.PathLike,
    *,
    provided_mask: str | os.PathLike | None = None,
    params: dict[str, Any] | None = None,
    item: str | None = None,
    frame: str | None = None,
) -> dict[str, Any]:
    """Segment and save the mask PNG; return {foreground_fraction, height, width}. Errors name item/frame."""
    try:
        mask = segment(name, photo_path, provided_mask=provided_mask, params=params)
    except InputError as exc:
        raise exc.for_item(item, frame) from exc
    save_mask(mask, out_mask)
    return {"foreground_fraction": float(mask.mean()), "height": mask.shape[0], "width": mask.shape[1]}
