"""Segment Anything from a local checkpoint, prompted by the food box or GrabCut's unprompted food."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from ..errors import ConfigError, InputError
from ..optional import optional_import
from .boxes import Box
from .config import SegmentConfig
from .grabcut import prompt_box
from .image import largest_component_filled, load_small, small_box, upsample


def segment_sam(photo_path: Path, box: Box | None, config: SegmentConfig, checkpoint: str | None) -> np.ndarray:
    """The food mask at the photo's size: SAM's best mask for the prompt box, its largest blob filled."""
    segment_anything = optional_import(
        "segment_anything",
        "segmenter 'sam' needs the segment_anything package: "
        "pip install 'git+https://github.com/facebookresearch/segment-anything.git' "
        "(or pip install segment-anything), then set params.checkpoint to a local "
        "sam_vit_b_01ec64.pth / sam_vit_l_0b3195.pth / sam_vit_h_4b8939.pth file",
    )
    SamPredictor, sam_model_registry = segment_anything.SamPredictor, segment_anything.sam_model_registry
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
    photo, full = load_small(photo_path, config)
    prompt = prompt_box(photo, config) if box is None else small_box(box, full, photo.shape[:2], photo_path)
    model = sam_model_registry[config.sam_model_type](checkpoint=str(checkpoint)).to(config.sam_device)
    predictor = SamPredictor(model)
    predictor.set_image(photo)
    masks, scores, _ = predictor.predict(box=np.asarray(prompt, float), multimask_output=True)
    best = np.asarray(masks[int(np.argmax(scores))], bool)
    return upsample(largest_component_filled(best), full)
