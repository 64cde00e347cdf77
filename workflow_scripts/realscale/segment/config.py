"""The segmenters' settings: one frozen record, which ``segment``'s params may override field by field."""

from __future__ import annotations

from dataclasses import dataclass


@dataclass(frozen=True)
class SegmentConfig:
    """Defaults shared by the segmenters (fractions are of the image area or side)."""

    min_foreground_fraction: float = 0.001  # below this the mask is "empty"
    max_foreground_fraction: float = 0.98  # above this the mask is "the whole image"
    max_side: int = 512  # photos are segmented at most this large (pixels), then upsampled
    plate_max_side: int = 320  # plates are found at most this large: 1 px is 0.3% of the scale
    centre_box_margin: float = 0.15  # centre box leaves this share of each side as background
    salient_box_padding: float = 0.1  # unprompted food box grows by this share of its size
    border_width: float = 0.02  # this share of each side is sure background
    grabcut_iterations: int = 5
    # unprompted GrabCut: the plate (white, or coloured and big) and the food on it
    plate_colour_radius: float = 10.0  # a*b* distance within which a pixel has the plate's colour ...
    plate_radius_chroma: float = 20.0  # ... growing in proportion above this plate chroma
    plate_min_lightness: float = 35.0  # L*: plates are bright
    plate_dark_step: float = 20.0  # plate pieces are at most this much darker (L*) than its median
    shadow_chroma: float = 24.0  # a*b* distance from a white plate's colour within which ...
    shadow_darkness: float = 0.8  # ... a pixel darker than this share of its L* is shadow
    shadow_min_lightness: float = 15.0  # L*: darker than this is not a shadow on the plate
    plate_neutral_chroma: float = 12.0  # a white plate's a*b* chroma is below this
    plate_min_fraction: float = 0.015  # a plate's own pixels cover at least this share of the photo
    plate_colour_min_fraction: float = 0.04  # a coloured plate's ellipse covers at least this share
    plate_min_fit: float = 0.9  # the plate's hull and its fitted ellipse lie this much within ...
    plate_fit_slack: float = 0.01  # ... this share of the side of each other
    plate_min_inside: float = 0.6  # share of the fitted ellipse that must lie inside the photo
    plate_max_border_share: float = 0.5  # a plate's outline runs along the photo's edge at most this much
    plate_max_edge_cover: float = 0.8  # ... and covers at most this share of any one edge
    plate_max_major: float = 1.3  # its ellipse is at most this many times the photo's longer side
    plate_min_contrast: float = 8.0  # Lab distance between a plate's edge and what lies just outside
    plate_edge: float = 5.0  # Lab gradient (per pixel) that parts a plate from a table of its colour
    plate_min_food_share: float = 0.03  # share of a white plate's hull that holds food ...
    plate_colour_min_food_share: float = 0.06  # ... of a coloured plate's ...
    plate_max_food_share: float = 0.7  # ... and at most, of any plate's
    plate_colour_width_margin: float = 1.2  # a coloured plate beats a white one only this much wider
    plate_candidates: int = 6  # colour peaks tried as the plate
    plate_zone: float = 0.02  # "on the plate": within its ellipse grown by this share of the side
    side_view_height: float = 0.5  # food may rise above a plate seen from the side this share of its width,
    side_view_reach: float = 0.35  # ... within this share of its width either side of its centre
    off_plate_ratio: float = 0.25  # a blob off the plate wins only if 1/this bigger than those on it
    table_distance: float = 12.0  # Lab distance (L weighted) from every border band's colour
    lightness_weight: float = 0.5  # shading changes L* more than colour
    seed: int = 0  # OpenCV's RNG seed for GrabCut's GMM initialisation
    sam_model_type: str = "vit_b"
    sam_device: str = "cpu"


DEFAULT_SEGMENT_CONFIG = SegmentConfig()
