"""Synthetic "phone photo of a meal": one food item on a plate on a table, rendered by Cycles.

Every photo carries size cues of fixed real size (table planks or checks,
cutlery), while the camera distance is set from a random *fill fraction* of the
frame: the food's pixel size alone says nothing about its real size.
Plates vary in diameter (as real plates do), so they are a weaker cue. Optionally a coin
of real size lies beside the food (its box is recorded as the frame's reference object), or a
bank card in its place, the camera takes the overhead and low side views people take, and the clean render goes through
a phone camera's exposure, white balance, blur, noise and JPEG (:mod:`.sensor`).
"""

from __future__ import annotations

import math
import time
from dataclasses import asdict, dataclass, replace
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import trimesh

from .. import blender
from ..errors import ConfigError, InputError
from ..io import save_image
from ..references import CARD_ASPECT
from ..seeding import rng_for, stable_seed
from . import materials
from .sensor import SensorEffects, SensorRanges, apply_sensor, sample_sensor

CUTLERY_CHOICES = ("none", "fork", "knife", "both")
#: Photo frames, width:height: square, or a phone's 4:3 held in landscape.
ASPECTS = ("1:1", "4:3")
VIEW_KINDS = ("top", "oblique", "side")  # overhead, today's three-quarter view, low side view
COIN_THICKNESS_M = 0.0019  # ~1.85 mm (1 yuan), 1.75 mm (US quarter), 2.33 mm (1 euro)
COIN_GAP_RANGE_M = (0.005, 0.03)  # from the food's (or the plate's) edge
# The coin lies beside the food, left or right of it as seen from the camera (degrees from the
# camera's azimuth), as in ECUSTFD's photos: about as far from the camera as the food, so its
# scale holds at the food. In front of the food (the old ±100° spread, centred on the camera) it
# was up to a third nearer, and the model learned a scale that real photos do not have.
COIN_BEARING_RANGE_DEG = (60.0, 100.0)
COIN_FRAME_MARGIN = 1.3  # the half frame at the food spans the coin's reach times this
COIN_MIN_PX = 6  # a coin narrower than this in the photo gives no usable scale
COIN_MIN_VISIBLE = 0.85  # visible pixels / the box's ellipse: below it the coin is partly hidden
CARD_THICKNESS_M = 0.00076  # ISO/IEC 7810 ID-1
CARD_CORNER_RADIUS_M = 0.00318
CARD_GAP_RANGE_M = (0.005, 0.03)  # from the plate's rim to the card's circumscribed circle
CARD_MIN_PX = 12  # a card shorter than this in the photo gives no usable scale
CARD_MIN_VISIBLE = 0.85  # visible pixels / the projected card's area: below it the card is partly hidden
PLATE_WELL_THICKNESS_M = 0.006  # food rests on the plate's flat well at this height
PLATE_RIM_HEIGHT_M = 0.02
PLATE_WELL_FRACTION = 0.72  # flat well radius / plate radius
KNIFE_LENGTH_M = 0.215  # a common table-knife length
FORK_LENGTH_M = 0.19
CUTLERY_GAP_M = 0.03  # from the plate's edge
TABLE_SIZE_M = 8.0
WALL_COLOR = (0.35, 0.33, 0.3)  # world colour seen above the table at low elevations


@dataclass(frozen=True)
class PhotoSettings:
    """Camera, scene and render settings of the synthetic meal photos (metres, degrees)."""

    resolution: int = 224  # frame width, pixels
    aspect: str = "1:1"  # frame width:height (ASPECTS); "4:3" is a phone's landscape frame
    samples: int = 8
    denoise: bool = True
    focal_mm: float = 26.0  # a phone's main camera, 35 mm-equivalent
    sensor_mm: float = 36.0
    distance_range_m: tuple[float, float] = (0.20, 0.45)
    fill_range: tuple[float, float] = (0.15, 0.50)  # food width / frame width
    elevation_range_deg: tuple[float, float] = (30.0, 75.0)
    plate_diameter_range_m: tuple[float, float] = (0.18, 0.30)
    look_jitter: float = 0.15  # aim offset, as a fraction of the half frame at the food
    sun_strength_range: tuple[float, float] = (2.0, 5.0)  # W/m^2
    sun_elevation_range_deg: tuple[float, float] = (35.0, 80.0)
    sun_angle_range_deg: tuple[float, float] = (3.0, 15.0)  # angular size: shadow softness
    color_temperature_range_k: tuple[float, float] = (3200.0, 6500.0)
    ambient_range: tuple[float, float] = (0.3, 0.8)  # world light strength
    cutlery_probability: float = 0.7
    plate_probability: float = 1.0  # below 1, some foods lie on the bare table (no plate)
    # (kind, weight) over VIEW_KINDS; "oblique" uses elevation_range_deg.
    view_mix: tuple[tuple[str, float], ...] = (("oblique", 1.0),)
    top_elevation_range_deg: tuple[float, float] = (80.0, 89.5)
    side_elevation_range_deg: tuple[float, float] = (10.0, 25.0)  # lower, a plate's rim can hide a flat food
    coin_probability: float = 0.0
    coins: tuple[tuple[str, float], ...] = ()  # (reference-object name, diameter m)
    card_probability: float = 0.0  # a card takes the coin's place where drawn
    cards: tuple[tuple[str, float], ...] = ()  # (reference-object name, long side m)
    sensor: SensorRanges | None = None  # None: the clean render is the photo
    max_bounces: int = 3
    threads: int = 1


@dataclass(frozen=True)
class FrameSpec:
    """Everything random about one photo, drawn up front so a frame re-renders identically."""

    frame_id: str
    plate_diameter_m: float
    distance_m: float  # used as-is when ``fill_fraction`` is None
    fill_fraction: float | None
    elevation_deg: float
    azimuth_deg: float
    look_jitter: tuple[float, float]  # in units of settings.look_jitter
    sun_strength: float
    sun_elevation_deg: float
    sun_azimuth_deg: float
    sun_angle_deg: float
    color_temperature_k: float
    ambient_strength: float
    table_style: str
    cutlery: str
    cutlery_flip: bool
    seed: int = 0
    view: str = "oblique"
    coin: str = ""  # reference-object name of the coin on the table, or "" for none
    coin_diameter_m: float = 0.0
    coin_bearing_deg: float = 0.0  # from the camera's azimuth: ±COIN_BEARING_RANGE_DEG, beside the food
    coin_gap_m: float = 0.0
    coin_on_plate: bool = False  # on the plate's well where there is room, else on the table
    coin_standing: bool = False  # on its edge facing the camera, as ECUSTFD's side views show it
    sensor: SensorEffects | None = None
    card: str = ""  # reference-object name of the card on the table (in the coin's place), or ""
    card_length_m: float = 0.0  # long side; the short side is references.CARD_ASPECT shorter
    card_bearing_deg: float = 0.0  # from the camera's azimuth, beside the plate as the coin is
    card_gap_m: float = 0.0
    card_yaw_deg: float = 0.0  # the card's long side from its bearing's direction
    plate: bool = True  # False: the food (and coin) lie on the bare table


#: FrameSpec's card fields: left out of a frame's scene record when it has no card, so that the
#: records of before the option are unchanged.
CARD_FIELDS = ("card", "card_length_m", "card_bearing_deg", "card_gap_m", "card_yaw_deg")


def sample_frame_specs(
    rng: np.random.Generator, frame_ids: Sequence[str], settings: PhotoSettings = PhotoSettings()
) -> list[FrameSpec]:
    """Draw one FrameSpec per frame id from ``rng`` (uniform within the settings' ranges)."""
    specs = []
    for frame_id in frame_ids:
        use_cutlery = rng.random() < settings.cutlery_probability
        specs.append(
            FrameSpec(
                frame_id=str(frame_id),
                plate_diameter_m=float(rng.uniform(*settings.plate_diameter_range_m)),
                distance_m=float(rng.uniform(*settings.distance_range_m)),
                fill_fraction=float(rng.uniform(*settings.fill_range)),
                elevation_deg=float(rng.uniform(*settings.elevation_range_deg)),
                azimuth_deg=float(rng.uniform(0.0, 360.0)),
                look_jitter=(float(rng.uniform(-1, 1)), float(rng.uniform(-1, 1))),
                sun_strength=float(rng.uniform(*settings.sun_strength_range)),
                sun_elevation_deg=float(rng.uniform(*settings.sun_elevation_range_deg)),
                sun_azimuth_deg=float(rng.uniform(0.0, 360.0)),
                sun_angle_deg=float(rng.uniform(*settings.sun_angle_range_deg)),
                color_temperature_k=float(rng.uniform(*settings.color_temperature_range_k)),
                ambient_strength=float(rng.uniform(*settings.ambient_range)),
                table_style=str(rng.choice(materials.TABLE_STYLES)),
                cutlery=str(rng.choice(CUTLERY_CHOICES[1:])) if use_cutlery else "none",
                cutlery_flip=bool(rng.random() < 0.5),
                seed=int(rng.integers(0, 2**31 - 1)),
            )
        )
    # The options below draw from each frame's own stream, so with all of them off the frames
    # (and the photos) are exactly those of before the options existed.
    return [_with_card(_with_options(spec, settings), settings) for spec in specs]


def _with_options(spec: FrameSpec, settings: PhotoSettings) -> FrameSpec:
    """The view kind, the coin and the sensor of one frame, drawn from its seed."""
    rng = rng_for("frame-options", spec.seed)
    changes: dict = {}
    kinds = [kind for kind, weight in settings.view_mix if weight > 0]
    if kinds != ["oblique"]:
        weights = np.array([weight for _, weight in settings.view_mix if weight > 0], dtype=float)
        kind = str(rng.choice(kinds, p=weights / weights.sum()))
        changes["view"] = kind
        if kind == "top":
            changes["elevation_deg"] = float(rng.uniform(*settings.top_elevation_range_deg))
        elif kind == "side":
            changes["elevation_deg"] = float(rng.uniform(*settings.side_elevation_range_deg))
    if settings.coins and rng.random() < settings.coin_probability:
        name, diameter = settings.coins[int(rng.integers(len(settings.coins)))]
        changes.update(
            coin=str(name),
            coin_diameter_m=float(diameter),
            coin_bearing_deg=float(rng.choice([-1.0, 1.0]) * rng.uniform(*COIN_BEARING_RANGE_DEG)),
            coin_gap_m=float(rng.uniform(*COIN_GAP_RANGE_M)),
            coin_on_plate=bool(rng.random() < 0.5),
            coin_standing=changes.get("view") == "side",
        )
    if settings.sensor is not None:
        changes["sensor"] = sample_sensor(rng, settings.sensor)
    # drawn last, so that frames with a plate are those of before the option existed
    if settings.plate_probability < 1.0 and rng.random() >= settings.plate_probability:
        changes.update(plate=False, coin_on_plate=False)
    return replace(spec, **changes) if changes else spec


def _with_card(spec: FrameSpec, settings: PhotoSettings) -> FrameSpec:
    """A card in place of the frame's coin, with ``card_probability``, from a stream of its own:
    at probability 0 nothing is drawn, and the other options' draws never change."""
    if not settings.cards or settings.card_probability <= 0:
        return spec
    rng = rng_for("frame-card", spec.seed)
    if rng.random() >= settings.card_probability:
        return spec
    name, length = settings.cards[int(rng.integers(len(settings.cards)))]
    return replace(
        spec,
        coin="",
        coin_diameter_m=0.0,
        coin_bearing_deg=0.0,
        coin_gap_m=0.0,
        coin_on_plate=False,
        coin_standing=False,
        card=str(name),
        card_length_m=float(length),
        card_bearing_deg=float(rng.choice([-1.0, 1.0]) * rng.uniform(*COIN_BEARING_RANGE_DEG)),
        card_gap_m=float(rng.uniform(*CARD_GAP_RANGE_M)),
        card_yaw_deg=float(rng.uniform(0.0, 180.0)),
    )


def frame_size(settings: PhotoSettings) -> tuple[int, int]:
    """(width, height) of a photo in pixels: ``resolution`` wide, as high as ``aspect`` makes it."""
    if settings.aspect not in ASPECTS:
        raise ConfigError(f"dataset.synthfood.photo.aspect must be one of {', '.join(ASPECTS)}, got {settings.aspect!r}")
    width, height = (int(part) for part in settings.aspect.split(":"))
    return settings.resolution, round(settings.resolution * height / width)


def frame_width_per_metre(settings: PhotoSettings) -> float:
    """Width of the frame (metres) seen at 1 m from the camera."""
    return settings.sensor_mm / settings.focal_mm


def camera_distance(
    spec: FrameSpec, food_width_m: float, settings: PhotoSettings, plate_diameter_m: float | None = None
) -> float:
    """Distance (metres) that makes the food fill ``spec.fill_fraction`` of the frame width, clamped.

    With a coin (and ``plate_diameter_m``), the camera steps back, within the same clamp, until
    the frame holds the coin too, as someone photographing a food with its reference would.
    """
    if spec.fill_fraction is None:
        return spec.distance_m
    wanted = food_width_m / (spec.fill_fraction * frame_width_per_metre(settings))
    if spec.coin and plate_diameter_m is not None:
        x, y, _ = coin_position(spec, food_width_m, plate_diameter_m)
        reach = math.hypot(x, y) + spec.coin_diameter_m / 2.0
        wanted = max(wanted, 2.0 * COIN_FRAME_MARGIN * reach / frame_width_per_metre(settings))
    if spec.card and plate_diameter_m is not None:
        x, y, _ = card_position(spec, plate_diameter_m)
        reach = math.hypot(x, y) + card_radius(spec.card_length_m)
        wanted = max(wanted, 2.0 * COIN_FRAME_MARGIN * reach / frame_width_per_metre(settings))
    low, high = settings.distance_range_m
    return float(np.clip(wanted, low, high))


def plate_mesh(diameter_m: float, segments: int = 64) -> tuple[np.ndarray, np.ndarray]:
    """A closed plate (flat well, sloped rim, foot) resting on z=0, centred on the z axis."""
    radius = diameter_m / 2.0
    well, rim, thick = PLATE_WELL_FRACTION * radius, PLATE_RIM_HEIGHT_M, PLATE_WELL_THICKNESS_M
    # (r, z) profile from the top centre, over the rim, back along the underside.
    profile = [
        (0.0, thick),
        (well, thick),
        (well + 0.45 * (radius - well), thick + 0.45 * (rim - thick)),
        (0.97 * radius, rim),
        (radius, rim - 0.003),
        (well + 0.4 * (radius - well), 0.45 * rim),
        (0.6 * radius, 0.0015),
        (0.55 * radius, 0.0),
        (0.5 * radius, 0.002),
        (0.0, 0.002),
    ]
    angles = np.linspace(0.0, 2.0 * np.pi, segments, endpoint=False)
    top_pole, bottom_pole = profile[0], profile[-1]
    rings = profile[1:-1]
    vertices = [(0.0, 0.0, top_pole[1])]
    for r, z in rings:
        vertices.extend((r * math.cos(a), r * math.sin(a), z) for a in angles)
    vertices.append((0.0, 0.0, bottom_pole[1]))
    vertices = np.asarray(vertices)
    faces = []
    ring_start = lambda i: 1 + i * segments  # noqa: E731
    for s in range(segments):
        faces.append((0, ring_start(0) + s, ring_start(0) + (s + 1) % segments))
    for i in range(len(rings) - 1):
        a, b = ring_start(i), ring_start(i + 1)
        for s in range(segments):
            t = (s + 1) % segments
            faces.append((a + s, b + s, b + t))
            faces.append((a + s, b + t, a + t))
    last = ring_start(len(rings) - 1)
    for s in range(segments):
        faces.append((len(vertices) - 1, last + (s + 1) % segments, last + s))
    mesh = trimesh.Trimesh(vertices, np.asarray(faces), process=True)
    mesh.fix_normals()
    return np.asarray(mesh.vertices), np.asarray(mesh.faces)


def _box(extents: Sequence[float], centre: Sequence[float]):
    box = trimesh.creation.box(extents=extents)
    box.apply_translation(centre)
    return box


def knife_mesh() -> tuple[np.ndarray, np.ndarray]:
    """A table knife 0.215 m long along +y, lying on z=0 (handle at -y)."""
    handle = _box((0.016, 0.095, 0.009), (0.0, -0.06, 0.0045))
    blade = _box((0.02, 0.12, 0.002), (0.0, 0.0475, 0.001))
    mesh = trimesh.util.concatenate([handle, blade])
    return np.asarray(mesh.vertices), np.asarray(mesh.faces)


def fork_mesh() -> tuple[np.ndarray, np.ndarray]:
    """A table fork 0.19 m long along +y, lying on z=0 (handle at -y)."""
    parts = [
        _box((0.014, 0.1, 0.006), (0.0, -0.045, 0.003)),
        _box((0.024, 0.045, 0.002), (0.0, 0.0275, 0.001)),
    ]
    for k in range(4):
        parts.append(_box((0.0035, 0.045, 0.002), (-0.009 + 0.006 * k, 0.0725, 0.001)))
    mesh = trimesh.util.concatenate(parts)
    return np.asarray(mesh.vertices), np.asarray(mesh.faces)


def coin_mesh(diameter_m: float, sections: int = 48) -> tuple[np.ndarray, np.ndarray]:
    """A coin (closed disc) of ``diameter_m`` lying on z=0, centred on the z axis."""
    coin = trimesh.creation.cylinder(radius=diameter_m / 2.0, height=COIN_THICKNESS_M, sections=sections)
    coin.apply_translation((0.0, 0.0, COIN_THICKNESS_M / 2.0))
    return np.asarray(coin.vertices), np.asarray(coin.faces)


def stand_coin(vertices: np.ndarray, azimuth_deg: float, diameter_m: float) -> np.ndarray:
    """A :func:`coin_mesh` turned onto its edge, its face toward a camera at ``azimuth_deg``."""
    v = np.asarray(vertices, dtype=float) - np.array([0.0, 0.0, COIN_THICKNESS_M / 2.0])
    v = np.column_stack([v[:, 2], v[:, 1], -v[:, 0]])  # the disc's axis from z to x (a proper rotation)
    c, s = math.cos(math.radians(azimuth_deg)), math.sin(math.radians(azimuth_deg))
    return np.column_stack([c * v[:, 0] - s * v[:, 1], s * v[:, 0] + c * v[:, 1], v[:, 2] + diameter_m / 2.0])


def coin_position(spec: FrameSpec, food_width_m: float, plate_diameter_m: float) -> tuple[float, float, float]:
    """Where the coin's centre lies (metres): beside the food on the plate's well when asked and
    there is room, else on the table just beyond the plate's rim, at ``coin_bearing_deg`` from the
    camera's azimuth."""
    radius = spec.coin_diameter_m / 2.0
    well = PLATE_WELL_FRACTION * plate_diameter_m / 2.0
    on_plate = food_width_m / 2.0 + spec.coin_gap_m + 2.0 * radius
    if spec.coin_on_plate and on_plate <= well:
        distance, height = on_plate - radius, PLATE_WELL_THICKNESS_M
    else:
        distance, height = plate_diameter_m / 2.0 + spec.coin_gap_m + radius, 0.0
    bearing = math.radians(spec.azimuth_deg + spec.coin_bearing_deg)
    return distance * math.cos(bearing), distance * math.sin(bearing), height


def coin_box(coin_mask: np.ndarray) -> str:
    """The coin's box "x0,y0,x1,y1" (x1, y1 exclusive) when the whole coin is seen, else "".

    A coin cut by the frame's edge, hidden in part behind the food, or only a few pixels wide
    would give a wrong scale, so such a frame records no reference object.
    """
    if not coin_mask.any():
        return ""
    rows, cols = np.nonzero(coin_mask)
    x0, x1, y0, y1 = int(cols.min()), int(cols.max()) + 1, int(rows.min()), int(rows.max()) + 1
    height, width = coin_mask.shape
    if x0 == 0 or y0 == 0 or x1 == width or y1 == height:
        return ""
    if max(x1 - x0, y1 - y0) < COIN_MIN_PX:
        return ""
    ellipse = math.pi / 4.0 * (x1 - x0) * (y1 - y0)
    if coin_mask.sum() < COIN_MIN_VISIBLE * ellipse:
        return ""
    return f"{x0},{y0},{x1},{y1}"


def placed_coin(spec: FrameSpec, food_width_m: float, plate_diameter_m: float) -> tuple[np.ndarray, np.ndarray]:
    """The frame's coin mesh (vertices, faces) where it lies, or stands, in the scene.

    A standing coin turns its face to the camera's azimuth, not to its own bearing from the food:
    turned to its bearing (up to 100 degrees off the camera), it was often seen edge-on.
    """
    vertices, faces = coin_mesh(spec.coin_diameter_m)
    if spec.coin_standing:
        vertices = stand_coin(vertices, spec.azimuth_deg, spec.coin_diameter_m)
    return vertices + np.array(coin_position(spec, food_width_m, plate_diameter_m)), faces


def card_radius(length_m: float) -> float:
    """Half the card's diagonal (metres): the circle that holds it, whichever way it turns."""
    return 0.5 * math.hypot(length_m, length_m / CARD_ASPECT)


def card_outline(length_m: float, corner_segments: int = 6) -> np.ndarray:
    """(n, 2) outline (metres, counter-clockwise) of a card centred at the origin, its long side on x."""
    half_x, half_y, r = length_m / 2.0, length_m / CARD_ASPECT / 2.0, CARD_CORNER_RADIUS_M
    points = []
    for k, (cx, cy) in enumerate([(half_x - r, half_y - r), (-half_x + r, half_y - r), (-half_x + r, -half_y + r), (half_x - r, -half_y + r)]):
        for a in np.linspace(k * math.pi / 2, (k + 1) * math.pi / 2, corner_segments):
            points.append((cx + r * math.cos(a), cy + r * math.sin(a)))
    return np.asarray(points)


def card_mesh(length_m: float) -> tuple[np.ndarray, np.ndarray]:
    """A closed, thin rounded-corner slab (CARD_THICKNESS_M) lying on z=0, centred on the z axis."""
    outline = card_outline(length_m)
    n = len(outline)
    bottom = np.column_stack([outline, np.zeros(n)])
    top = np.column_stack([outline, np.full(n, CARD_THICKNESS_M)])
    vertices = np.vstack([bottom, top, [[0.0, 0.0, 0.0], [0.0, 0.0, CARD_THICKNESS_M]]])
    faces = []
    for i in range(n):
        j = (i + 1) % n
        faces += [(2 * n, j, i), (2 * n + 1, n + i, n + j), (i, j, n + j), (i, n + j, n + i)]
    return vertices, np.asarray(faces)


def card_position(spec: FrameSpec, plate_diameter_m: float) -> tuple[float, float, float]:
    """Where the card's centre lies (metres): on the table beyond the plate's rim, at
    ``card_bearing_deg`` from the camera's azimuth (beside the food, as a coin lies)."""
    distance = plate_diameter_m / 2.0 + spec.card_gap_m + card_radius(spec.card_length_m)
    bearing = math.radians(spec.azimuth_deg + spec.card_bearing_deg)
    return distance * math.cos(bearing), distance * math.sin(bearing), 0.0


def card_yaw(spec: FrameSpec) -> float:
    """The card's turn about z (radians): its bearing's direction plus its own yaw."""
    return math.radians(spec.azimuth_deg + spec.card_bearing_deg + spec.card_yaw_deg)


def card_corners(spec: FrameSpec, plate_diameter_m: float) -> np.ndarray:
    """(4, 3) world corners (metres) of the card's top face, square-cornered."""
    half_x, half_y = spec.card_length_m / 2.0, spec.card_length_m / CARD_ASPECT / 2.0
    local = np.array([[half_x, half_y], [-half_x, half_y], [-half_x, -half_y], [half_x, -half_y]])
    c, s = math.cos(card_yaw(spec)), math.sin(card_yaw(spec))
    x, y, z = card_position(spec, plate_diameter_m)
    turned = local @ np.array([[c, s], [-s, c]])
    return np.column_stack([turned[:, 0] + x, turned[:, 1] + y, np.full(4, z + CARD_THICKNESS_M)])


def card_box(card_mask: np.ndarray, corners_px: np.ndarray) -> str:
    """The card's box "x0,y0,x1,y1" (x1, y1 exclusive) when the whole card is seen, else "".

    As for a coin: a card cut by the frame's edge, partly hidden (fewer visible pixels than
    CARD_MIN_VISIBLE of its projected ``corners_px`` quad's area) or too small gives no box.
    """
    if not card_mask.any():
        return ""
    rows, cols = np.nonzero(card_mask)
    x0, x1, y0, y1 = int(cols.min()), int(cols.max()) + 1, int(rows.min()), int(rows.max()) + 1
    height, width = card_mask.shape
    if x0 == 0 or y0 == 0 or x1 == width or y1 == height or max(x1 - x0, y1 - y0) < CARD_MIN_PX:
        return ""
    x, y = np.asarray(corners_px, dtype=float).T
    area = 0.5 * abs(np.dot(x, np.roll(y, 1)) - np.dot(y, np.roll(x, 1)))
    if card_mask.sum() < CARD_MIN_VISIBLE * area:
        return ""
    return f"{x0},{y0},{x1},{y1}"


def _spherical(distance: float, elevation_deg: float, azimuth_deg: float) -> np.ndarray:
    el, az = math.radians(elevation_deg), math.radians(azimuth_deg)
    return distance * np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])


class _MealScene:
    """The bpy scene of one item; per-frame parts (plate, cutlery, lights, table) are rebuilt."""

    def __init__(
        self,
        vertices: np.ndarray,
        faces: np.ndarray,
        category: str,
        settings: PhotoSettings,
        seed: int,
        colours: np.ndarray | None = None,
    ):
        bpy = blender.import_bpy()
        self.bpy = bpy
        self.settings = settings
        blender.fresh_cycles_scene(settings, seed, frame_size(settings), background=WALL_COLOR, view_transform="AgX")
        lifted = np.asarray(vertices, dtype=float) + np.array([0.0, 0.0, PLATE_WELL_THICKNESS_M])
        self.food = blender.add_trimesh(lifted, faces, "food", smooth=True)
        if colours is None:
            blender.assign_material(self.food, materials.food_material(category, rng_for("food-look", seed)))
        else:  # a scan's texture or vertex colours (meshes_csv)
            blender.assign_material(self.food, materials.scan_material(blender.add_vertex_colours(self.food, colours)))
        self.food_top = float(lifted[:, 2].max())
        self.camera = blender.add_camera(settings.focal_mm, settings.sensor_mm)
        table_v = np.array([[-1, -1, 0], [1, -1, 0], [1, 1, 0], [-1, 1, 0]], dtype=float) * TABLE_SIZE_M / 2
        self.table = blender.add_trimesh(table_v, np.array([[0, 1, 2], [0, 2, 3]]), "table", smooth=False)
        self.table_materials = {}
        self.metal = materials.metal_material()
        sun_data = bpy.data.lights.new("sun", "SUN")
        sun_data.use_temperature = True  # Blender >= 4.5: colour from a black-body temperature
        self.sun = bpy.data.objects.new("sun", sun_data)
        bpy.context.scene.collection.objects.link(self.sun)
        self.frame_objects: list = []

    def _clear_frame_objects(self) -> None:
        for obj in self.frame_objects:
            mesh = obj.data
            self.bpy.data.objects.remove(obj)
            self.bpy.data.meshes.remove(mesh)
        self.frame_objects = []

    def set_frame(self, spec: FrameSpec, food_width_m: float, food_height_m: float) -> dict:
        """Lay the table for ``spec`` and aim the camera; return the camera facts of this frame."""
        settings = self.settings
        self._clear_frame_objects()
        self.bpy.context.scene.cycles.seed = spec.seed % (2**31)
        rng = rng_for("frame-look", spec.seed)
        plate_diameter = max(spec.plate_diameter_m, food_width_m / PLATE_WELL_FRACTION)
        self.plate = None
        if spec.plate:
            self.plate = blender.add_trimesh(*plate_mesh(plate_diameter), "plate", smooth=True)
            blender.assign_material(self.plate, materials.plate_material(rng))
            self.frame_objects.append(self.plate)
        else:
            plate_diameter = food_width_m  # the coin and cutlery lie just beyond the food's edge
        self.food.location = (0.0, 0.0, 0.0 if spec.plate else -PLATE_WELL_THICKNESS_M)
        self._add_cutlery(spec, plate_diameter)
        self.coin = None
        if spec.coin:
            vertices, faces = placed_coin(spec, food_width_m, plate_diameter)
            self.coin = blender.add_trimesh(vertices, faces, "coin", smooth=False)
            blender.assign_material(self.coin, self.metal)
            self.frame_objects.append(self.coin)
        self.card = self._add_card(spec, plate_diameter) if spec.card else None
        if spec.table_style not in self.table_materials:
            self.table_materials[spec.table_style] = materials.table_material(spec.table_style, rng)
        blender.assign_material(self.table, self.table_materials[spec.table_style])
        # Shift the table pattern per frame so plank seams and checks do not sit at the same spot.
        self.table.location = (float(rng.uniform(-0.5, 0.5)), float(rng.uniform(-0.5, 0.5)), 0.0)

        sun = self.sun.data
        sun.energy = spec.sun_strength
        sun.angle = math.radians(spec.sun_angle_deg)
        sun.temperature = spec.color_temperature_k
        blender.look_at(self.sun, _spherical(1.0, spec.sun_elevation_deg, spec.sun_azimuth_deg), (0, 0, 0))
        blender.set_world_color(WALL_COLOR, spec.ambient_strength)

        distance = camera_distance(spec, food_width_m, settings, plate_diameter)
        half_frame = 0.5 * distance * frame_width_per_metre(settings)
        right = np.array(
            [-math.sin(math.radians(spec.azimuth_deg)), math.cos(math.radians(spec.azimuth_deg)), 0.0]
        )
        toward = np.array(
            [math.cos(math.radians(spec.azimuth_deg)), math.sin(math.radians(spec.azimuth_deg)), 0.0]
        )
        target = np.array([0.0, 0.0, (PLATE_WELL_THICKNESS_M if spec.plate else 0.0) + 0.4 * food_height_m])
        target += (
            settings.look_jitter * half_frame * (spec.look_jitter[0] * right + spec.look_jitter[1] * toward)
        )
        position = target + _spherical(distance, spec.elevation_deg, spec.azimuth_deg)
        blender.look_at(self.camera, position, target)
        return {
            "distance_m": distance,
            "plate_diameter_m": plate_diameter if spec.plate else float("nan"),
            "layout_diameter_m": plate_diameter,  # what the coin, card and cutlery were laid around
            "target": target,
            "position": position,
        }

    def _add_card(self, spec: FrameSpec, plate_diameter: float):
        """The frame's card, built in its own frame (its look's patterns follow it) and placed."""
        card = blender.add_trimesh(*card_mesh(spec.card_length_m), "card", smooth=False)
        card.location = card_position(spec, plate_diameter)
        card.rotation_euler = (0.0, 0.0, card_yaw(spec))
        look = materials.card_look(rng_for("card-look", spec.seed))
        blender.assign_material(card, materials.card_material(look, spec.card_length_m, spec.card_length_m / CARD_ASPECT))
        self.frame_objects.append(card)
        return card

    def _add_cutlery(self, spec: FrameSpec, plate_diameter: float) -> None:
        if spec.cutlery == "none":
            return
        offset = plate_diameter / 2.0 + CUTLERY_GAP_M
        pieces = {
            "fork": [(fork_mesh, -1)],
            "knife": [(knife_mesh, 1)],
            "both": [(fork_mesh, -1), (knife_mesh, 1)],
        }
        for make, side in pieces[spec.cutlery]:
            side = -side if spec.cutlery_flip else side
            vertices, faces = make()
            vertices = vertices + np.array([side * offset, 0.0, 0.0])
            obj = blender.add_trimesh(vertices, faces, make.__name__, smooth=False)
            blender.assign_material(obj, self.metal)
            self.frame_objects.append(obj)


def render_item_photos(
    vertices: np.ndarray,
    faces: np.ndarray,
    category: str,
    frames: Sequence[FrameSpec],
    photo_paths: Sequence[str | Path],
    mask_paths: Sequence[str | Path],
    plate_mask_paths: Sequence[str | Path],
    settings: PhotoSettings = PhotoSettings(),
    log: Callable[[str], None] = print,
    item_id: str | None = None,
    colours: np.ndarray | None = None,
) -> list[dict]:
    """Photograph one food mesh (metres, resting on z=0, centred at x=y=0) for every frame, in one bpy session.

    ``colours`` (RGBA (V, 4) uint8, a scan's own) paint the food in place of its category's look.

    Writes per frame an RGB photo PNG, a food mask PNG and a visible-plate mask
    PNG (uint8 0/255), each atomically. Returns one dict per frame: frame_id,
    intrinsics in pixels (fx, fy, cx, cy, width, height), camera pose
    (distance_m, elevation_deg, azimuth_deg, camera_to_world 4x4), plate_diameter_m,
    food_area_fraction, plate_area_fraction, food_width_fraction, table_style,
    cutlery, view, ref_object and ref_box (the coin or card, where it is wholly seen), seconds.
    """
    name = item_id or category
    if not (len(frames) == len(photo_paths) == len(mask_paths) == len(plate_mask_paths)):
        raise ValueError("frames, photo_paths, mask_paths and plate_mask_paths must have the same length")
    vertices, faces = blender.check_mesh_arrays(vertices, faces, f"food mesh of item {name}")
    extent = vertices.max(axis=0) - vertices.min(axis=0)
    food_width, food_height = float(max(extent[0], extent[1])), float(extent[2])
    if food_width <= 0.0 or food_height <= 0.0:
        raise InputError(f"food mesh of item {name} is flat (extent {extent.tolist()} m)", item=item_id)
    intrinsics = blender.pinhole_intrinsics(settings.focal_mm, settings.sensor_mm, *frame_size(settings))
    scene = _MealScene(vertices, faces, category, settings, seed=stable_seed("item", name), colours=colours)
    records = []
    for spec, photo_path, mask_path, plate_path in zip(frames, photo_paths, mask_paths, plate_mask_paths):
        started = time.perf_counter()
        placed = scene.set_frame(spec, food_width, food_height)
        photo, masks = _shoot_frame(scene, photo_path)
        food_mask, plate_mask = masks["food"], masks["plate"]
        ref_box = _reference_box(scene, spec, placed, masks, intrinsics)
        if spec.sensor is not None:
            photo = apply_sensor(np.ascontiguousarray(photo), spec.sensor)
        if not food_mask.any():
            raise InputError(
                f"food is not visible in photo {photo_path} (camera misses it)",
                path=photo_path,
                item=item_id,
                frame=spec.frame_id,
            )
        save_image(photo_path, photo)
        save_image(mask_path, food_mask.astype(np.uint8) * 255)
        save_image(plate_path, plate_mask.astype(np.uint8) * 255)
        camera_to_world = np.array(scene.camera.matrix_world, dtype=float)
        seconds = time.perf_counter() - started
        record = _frame_record(spec, placed, food_mask, plate_mask, ref_box, camera_to_world, seconds)
        records.append({"frame_id": spec.frame_id, **intrinsics.as_dict(), **record})
        log(f"item {name} frame {spec.frame_id} done in {seconds:.2f} s")
    return records


def _reference_box(scene: _MealScene, spec: FrameSpec, placed: dict, masks: dict, intrinsics) -> str:
    """The box of the frame's coin or card where it is wholly seen, else ""."""
    if "card" in masks:
        corners = card_corners(spec, placed["layout_diameter_m"])
        camera = np.array(scene.camera.matrix_world, dtype=float)
        return card_box(masks["card"], blender.project_points(corners, camera, intrinsics))
    return coin_box(masks["coin"]) if "coin" in masks else ""


def _shoot_frame(scene: _MealScene, photo_path: str | Path) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """The RGB render of the scene's current frame and its food, plate (and coin) masks."""
    with blender.scratch_directory(
        Path(photo_path).parent if Path(photo_path).parent.exists() else None
    ) as scratch:
        photo = blender.render_rgba(scratch)[..., :3]
        labelled = {"food": scene.food}
        for name, obj in (("plate", scene.plate), ("coin", scene.coin), ("card", scene.card)):
            if obj is not None:
                labelled[name] = obj
        masks = blender.render_label_masks(labelled, scratch)
    masks.setdefault("plate", np.zeros_like(masks["food"]))
    return photo, masks


def _frame_record(
    spec: FrameSpec,
    placed: dict,
    food_mask: np.ndarray,
    plate_mask: np.ndarray,
    ref_box: str,
    camera_to_world: np.ndarray,
    seconds: float,
) -> dict:
    """A frame's record after its frame_id and intrinsics: pose, plate, mask fractions, look, coin box."""
    columns = np.flatnonzero(food_mask.any(axis=0))
    return {
        "distance_m": placed["distance_m"],
        "elevation_deg": spec.elevation_deg,
        "azimuth_deg": spec.azimuth_deg,
        "camera_to_world": camera_to_world.tolist(),
        "plate_diameter_m": placed["plate_diameter_m"],
        "food_area_fraction": float(food_mask.mean()),
        "plate_area_fraction": float(plate_mask.mean()),
        "food_width_fraction": float((columns[-1] - columns[0] + 1) / food_mask.shape[1]),
        "table_style": spec.table_style,
        "cutlery": spec.cutlery,
        "view": spec.view,
        "ref_object": (spec.card or spec.coin) if ref_box else "",
        "ref_box": ref_box,
        "seconds": seconds,
    }


def spec_as_dict(spec: FrameSpec) -> dict:
    """A FrameSpec as a JSON-ready dict, without the fields of the options a frame does not use
    (a card, a bare table), so that the records of before the options are unchanged."""
    record = asdict(spec)
    if spec.plate:
        del record["plate"]
    return record if spec.card else {k: v for k, v in record.items() if k not in CARD_FIELDS}
