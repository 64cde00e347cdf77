"""Procedural, watertight food meshes at true scale (metres, z up, resting on z=0).

Every category has a generator that draws its own shape parameters (aspect
ratios, low-frequency surface noise, bends, bites) from a numpy Generator, so a
seed fixes the item. Generators build at roughly the right scale; the mesh is
then scaled uniformly so that its measured size (see :func:`measure_size`)
equals the drawn size exactly, bitten (apple, cookie: the size stays that of the
whole item, the volume is what is left), and placed centred on x=y=0 with its
lowest point on z=0.

The closed-form blocks (:func:`sphere`, :func:`ellipsoid`, :func:`torus`,
:func:`box`, :func:`cylinder`, :func:`spherical_cap`) each have an analytic
volume (``*_volume``) that the tests compare against.
"""

from __future__ import annotations

import math
from dataclasses import dataclass, field, replace
from typing import Any, Callable

import manifold3d
import numpy as np
import trimesh

from ..errors import ConfigError
from ..foods import GENERATORS, FoodSpec, sample_size
from ..units import ML_PER_CUBIC_METRE



@dataclass(frozen=True)
class ShapeConfig:
    """Tessellation and variation settings shared by all generators."""

    segments: int = 48  # around a solid of revolution
    rings: int = 24  # pole to pole on spheres and ellipsoids
    torus_major_segments: int = 48
    torus_minor_segments: int = 32
    banana_rings: int = 40
    banana_segments: int = 20
    slab_outline_points: int = 64
    noise_terms: int = 6
    noise_frequency: float = 0.7  # cycles across a unit direction: low-frequency lumps only
    bite_probability: float = 0.35
    bite_segments: int = 24
    max_faces: int = 6000


DEFAULT_SHAPE_CONFIG = ShapeConfig()


@dataclass
class FoodMesh:
    """A generated item: mesh in metres, resting on z=0 and centred on x=y=0."""

    mesh: trimesh.Trimesh
    size: float  # in the spec's size_dim units (metres, or mL for volume)
    volume_ml: float
    extents_m: np.ndarray  # (3,) bounding-box extents in metres
    params: dict[str, Any] = field(default_factory=dict)  # JSON-serialisable shape parameters


# --------------------------------------------------------------------------- analytic volumes (m^3)


def sphere_volume(radius: float) -> float:
    return 4.0 / 3.0 * math.pi * radius**3


def ellipsoid_volume(radii: tuple[float, float, float]) -> float:
    a, b, c = radii
    return 4.0 / 3.0 * math.pi * a * b * c


def torus_volume(major_r: float, minor_r: float, minor_height: float | None = None) -> float:
    """Volume of a torus whose tube is an ellipse (minor_r across, minor_height up; m^3)."""
    semi_height = minor_r if minor_height is None else minor_height
    return 2.0 * math.pi * major_r * math.pi * minor_r * semi_height


def box_volume(extents: tuple[float, float, float], radius: float = 0.0) -> float:
    """Volume of a box with edges rounded by ``radius`` (a Minkowski sum with a sphere; m^3)."""
    a, b, c = (e - 2.0 * radius for e in extents)
    return (
        a * b * c
        + 2.0 * radius * (a * b + b * c + c * a)
        + math.pi * radius**2 * (a + b + c)
        + sphere_volume(radius)
    )


def cylinder_volume(radius: float, height: float) -> float:
    return math.pi * radius**2 * height


def spherical_cap_volume(base_radius: float, height: float) -> float:
    return math.pi * height * (3.0 * base_radius**2 + height**2) / 6.0


# --------------------------------------------------------------------------- mesh construction


def _oriented(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Flip the winding if needed so that normals point outward (positive volume)."""
    if mesh.volume < 0:
        mesh.invert()
    return mesh


def _closed_tube(rings: np.ndarray, start_pole: np.ndarray, end_pole: np.ndarray) -> trimesh.Trimesh:
    """Close a stack of rings (R, S, 3) with a pole at each end into one watertight mesh."""
    n_rings, n_seg, _ = rings.shape
    vertices = np.vstack([start_pole[None], rings.reshape(-1, 3), end_pole[None]])
    j = np.arange(n_seg)
    j_next = (j + 1) % n_seg

    def ring_index(r: int, k: np.ndarray) -> np.ndarray:
        return 1 + r * n_seg + k

    faces = [np.column_stack([np.zeros(n_seg, int), ring_index(0, j_next), ring_index(0, j)])]
    for r in range(n_rings - 1):
        a, b = ring_index(r, j), ring_index(r, j_next)
        c, d = ring_index(r + 1, j), ring_index(r + 1, j_next)
        faces.append(np.column_stack([a, b, d]))
        faces.append(np.column_stack([a, d, c]))
    last = len(vertices) - 1
    faces.append(
        np.column_stack([np.full(n_seg, last), ring_index(n_rings - 1, j), ring_index(n_rings - 1, j_next)])
    )
    return _oriented(trimesh.Trimesh(vertices, np.vstack(faces), process=True))


def lathe(
    radii: np.ndarray,
    heights: np.ndarray,
    segments: int = DEFAULT_SHAPE_CONFIG.segments,
    ring_scale: np.ndarray | None = None,
) -> trimesh.Trimesh:
    """Solid of revolution about z from a profile running pole to pole (radii[0] = radii[-1] = 0; m).

    ``ring_scale`` (len(radii) - 2, segments) multiplies the radius of each ring vertex (pleats, lumps).
    """
    radii = np.asarray(radii, float)
    heights = np.asarray(heights, float)
    inner_r, inner_z = radii[1:-1], heights[1:-1]
    phi = 2.0 * np.pi * np.arange(segments) / segments
    scale = np.ones((len(inner_r), segments)) if ring_scale is None else np.asarray(ring_scale, float)
    ring_r = inner_r[:, None] * scale
    rings = np.stack(
        [ring_r * np.cos(phi), ring_r * np.sin(phi), np.broadcast_to(inner_z[:, None], ring_r.shape)],
        axis=-1,
    )
    return _closed_tube(rings, np.array([0.0, 0.0, heights[0]]), np.array([0.0, 0.0, heights[-1]]))


def ellipsoid(
    radii: tuple[float, float, float],
    segments: int = DEFAULT_SHAPE_CONFIG.segments,
    rings: int = DEFAULT_SHAPE_CONFIG.rings,
) -> trimesh.Trimesh:
    """Ellipsoid centred at the origin with semi-axes ``radii`` (m)."""
    theta = np.pi * np.arange(rings + 1) / rings
    mesh = lathe(np.sin(theta), -np.cos(theta), segments)
    mesh.apply_scale(np.asarray(radii, float))
    return mesh


def sphere(
    radius: float, segments: int = DEFAULT_SHAPE_CONFIG.segments, rings: int = DEFAULT_SHAPE_CONFIG.rings
) -> trimesh.Trimesh:
    """Sphere centred at the origin (m)."""
    return ellipsoid((radius, radius, radius), segments, rings)


def torus(
    major_r: float,
    minor_r: float,
    minor_height: float | None = None,
    major_segments: int = DEFAULT_SHAPE_CONFIG.torus_major_segments,
    minor_segments: int = DEFAULT_SHAPE_CONFIG.torus_minor_segments,
    tube_scale: np.ndarray | None = None,
) -> trimesh.Trimesh:
    """Torus about z; the tube is an ellipse minor_r across and minor_height up (m).

    ``tube_scale`` (major_segments, minor_segments) multiplies each tube offset (lumps).
    """
    semi_height = minor_r if minor_height is None else minor_height
    u = 2.0 * np.pi * np.arange(major_segments) / major_segments
    v = 2.0 * np.pi * np.arange(minor_segments) / minor_segments
    uu, vv = np.meshgrid(u, v, indexing="ij")
    scale = np.ones_like(uu) if tube_scale is None else np.asarray(tube_scale, float)
    radial = major_r + minor_r * np.cos(vv) * scale
    grid = np.stack([radial * np.cos(uu), radial * np.sin(uu), semi_height * np.sin(vv) * scale], axis=-1)
    vertices = grid.reshape(-1, 3)
    i = np.arange(major_segments)[:, None]
    j = np.arange(minor_segments)[None, :]
    i1, j1 = (i + 1) % major_segments, (j + 1) % minor_segments

    def index(a: np.ndarray, b: np.ndarray) -> np.ndarray:
        return np.broadcast_to(a * minor_segments + b, (major_segments, minor_segments)).ravel()

    faces = np.vstack(
        [
            np.column_stack([index(i, j), index(i1, j), index(i1, j1)]),
            np.column_stack([index(i, j), index(i1, j1), index(i, j1)]),
        ]
    )
    return _oriented(trimesh.Trimesh(vertices, faces, process=True))


def box(
    extents: tuple[float, float, float], radius: float = 0.0, corner_subdivisions: int = 2
) -> trimesh.Trimesh:
    """Box centred at the origin (m); ``radius`` > 0 rounds every edge and corner."""
    extents = np.asarray(extents, float)
    if radius <= 0:
        return trimesh.creation.box(extents=extents)
    if radius * 2 >= extents.min():
        raise ValueError(f"rounding radius {radius} m too large for box extents {extents.tolist()} m")
    corner_points = trimesh.creation.icosphere(subdivisions=corner_subdivisions, radius=radius).vertices
    inner_half = extents / 2.0 - radius
    corners = np.array([[sx, sy, sz] for sx in (-1, 1) for sy in (-1, 1) for sz in (-1, 1)]) * inner_half
    points = (corners[:, None, :] + corner_points[None, :, :]).reshape(-1, 3)
    return _oriented(trimesh.convex.convex_hull(points))


def cylinder(radius: float, height: float, segments: int = 64) -> trimesh.Trimesh:
    """Upright cylinder standing on z=0 (m)."""
    return lathe(np.array([0.0, radius, radius, 0.0]), np.array([0.0, 0.0, height, height]), segments)


def spherical_cap(
    base_radius: float, height: float, segments: int = DEFAULT_SHAPE_CONFIG.segments, arc_points: int = 16
) -> trimesh.Trimesh:
    """Spherical cap (dome) on z=0 with the given base radius and height (m)."""
    sphere_r = (base_radius**2 + height**2) / (2.0 * height)
    centre_z = height - sphere_r
    base_angle = math.atan2(base_radius, -centre_z)  # polar angle of the rim seen from the centre
    angles = np.linspace(base_angle, 0.0, arc_points + 1)
    radii = np.concatenate([[0.0], sphere_r * np.sin(angles[:-1]), [0.0]])
    heights = np.concatenate([[0.0], centre_z + sphere_r * np.cos(angles[:-1]), [height]])
    radii[1], heights[1] = base_radius, 0.0  # the rim lies exactly on z=0
    return lathe(radii, heights, segments)


def slab(outline: np.ndarray, thickness: float, chamfer: float = 0.0) -> trimesh.Trimesh:
    """Prism on z=0 from a star-shaped outline (K, 2) around the origin, edges chamfered (m)."""
    outline = np.asarray(outline, float)
    mean_radius = float(np.linalg.norm(outline, axis=1).mean())
    inset = 1.0 - chamfer / mean_radius
    layers = (
        [(inset, 0.0), (1.0, chamfer), (1.0, thickness - chamfer), (inset, thickness)]
        if chamfer > 0
        else [
            (1.0, 0.0),
            (1.0, thickness),
        ]
    )
    rings = np.stack([np.column_stack([outline * s, np.full(len(outline), z)]) for s, z in layers])
    return _closed_tube(rings, np.array([0.0, 0.0, 0.0]), np.array([0.0, 0.0, thickness]))


# --------------------------------------------------------------------------- variation helpers


class SmoothNoise:
    """A smooth random field on directions: a few low-frequency plane waves, |value| <= amplitude."""

    def __init__(self, rng: np.random.Generator, amplitude: float, terms: int, frequency: float):
        self.waves = rng.normal(size=(terms, 3)) * frequency * 2.0 * np.pi
        self.phases = rng.uniform(0.0, 2.0 * np.pi, terms)
        weights = rng.uniform(0.5, 1.0, terms)
        self.weights = amplitude * weights / weights.sum()

    def __call__(self, directions: np.ndarray) -> np.ndarray:
        return np.cos(directions @ self.waves.T + self.phases) @ self.weights


def _lumpy(
    mesh: trimesh.Trimesh,
    rng: np.random.Generator,
    amplitude: float,
    config: ShapeConfig,
    centre: np.ndarray | None = None,
) -> trimesh.Trimesh:
    """Scale each vertex about ``centre`` (default the origin) by 1 + a :class:`SmoothNoise` of
    ``amplitude`` over its direction; a centre on z=0 keeps a flat base flat."""
    noise = SmoothNoise(rng, amplitude, config.noise_terms, config.noise_frequency)
    centre = np.zeros(3) if centre is None else centre
    offsets = mesh.vertices - centre
    half = np.maximum(np.abs(offsets).max(axis=0), 1e-12)
    directions = offsets / half
    directions /= np.maximum(np.linalg.norm(directions, axis=1, keepdims=True), 1e-12)
    vertices = centre + offsets * (1.0 + noise(directions))[:, None]
    return _oriented(trimesh.Trimesh(vertices, mesh.faces, process=True))


def _to_manifold(mesh: trimesh.Trimesh) -> "manifold3d.Manifold":
    """A watertight trimesh as a manifold3d solid (float32 vertices)."""
    return manifold3d.Manifold(
        manifold3d.Mesh(vert_properties=np.asarray(mesh.vertices, np.float32), tri_verts=np.asarray(mesh.faces, np.uint32))
    )


def _from_manifold(solid: "manifold3d.Manifold") -> trimesh.Trimesh:
    """A manifold3d solid back as an outward-facing trimesh."""
    result = solid.to_mesh()
    return _oriented(
        trimesh.Trimesh(np.asarray(result.vert_properties)[:, :3], np.asarray(result.tri_verts), process=True)
    )


def _subtract(mesh: trimesh.Trimesh, cutter: trimesh.Trimesh) -> trimesh.Trimesh:
    """Boolean difference mesh - cutter with manifold3d (both watertight)."""
    return _from_manifold(_to_manifold(mesh) - _to_manifold(cutter))


def _nominal_length(size: float, size_dim: str) -> float:
    """A characteristic length in metres for a size (mL volumes become a cube root)."""
    return (size / ML_PER_CUBIC_METRE) ** (1.0 / 3.0) if size_dim == "volume" else size


def _rotate_axis_z_to_x(mesh: trimesh.Trimesh) -> trimesh.Trimesh:
    """Lay a solid of revolution on its side (its axis along x)."""
    mesh.apply_transform(trimesh.transformations.rotation_matrix(math.pi / 2.0, [0.0, 1.0, 0.0]))
    return mesh


def _u(rng: np.random.Generator, low: float, high: float) -> float:
    return float(rng.uniform(low, high))


# --------------------------------------------------------------------------- generators

# A generator returns the mesh near its true size, its drawn parameters, and how it may be bitten (or None).
Generator = Callable[
    [np.random.Generator, float, str, ShapeConfig], tuple[trimesh.Trimesh, dict[str, Any], "BiteStyle | None"]
]
_GENERATORS: dict[str, Generator] = {}


def _generator(name: str) -> Callable[[Generator], Generator]:
    if name not in GENERATORS:
        raise RuntimeError(f"generator {name!r} is not listed in realscale.foods.GENERATORS")

    def register(function: Generator) -> Generator:
        _GENERATORS[name] = function
        return function

    return register


def _round_fruit(
    rng: np.random.Generator,
    radius: float,
    config: ShapeConfig,
    aspect: float,
    shoulder: float,
    top_dimple: float,
    bottom_dimple: float,
    dimple_width: float,
    noise_amplitude: float,
) -> trimesh.Trimesh:
    """Pome/citrus family: a sphere, squashed by ``aspect``, wider on top, with cavities at the poles."""
    theta = np.pi * np.arange(config.rings + 1) / config.rings
    dimple = top_dimple * np.exp(-((theta / dimple_width) ** 2)) + bottom_dimple * np.exp(
        -(((np.pi - theta) / dimple_width) ** 2)
    )
    radii = radius * np.sin(theta) * (1.0 + shoulder * np.cos(theta))
    heights = aspect * radius * np.cos(theta) * (1.0 - dimple)
    radii[0] = radii[-1] = 0.0
    mesh = lathe(radii[::-1], heights[::-1], config.segments)
    return _lumpy(mesh, rng, noise_amplitude, config)


@dataclass(frozen=True)
class BiteStyle:
    """How a category may be bitten: bite radius as a fraction of the half-width; flat foods get an upright cut."""

    radius_frac: tuple[float, float]
    flat: bool


def _side_bite(
    rng: np.random.Generator, mesh: trimesh.Trimesh, config: ShapeConfig, style: BiteStyle
) -> tuple[trimesh.Trimesh, dict[str, Any]]:
    """Maybe take a bite from the side: an ellipsoid (or, for flat foods, an upright cylinder) removed."""
    if rng.uniform() >= config.bite_probability:
        return mesh, {"bite": False}
    half_width = float(np.max(np.abs(mesh.vertices[:, :2] - mesh.bounds.mean(axis=0)[:2])))
    lo, hi = mesh.bounds[:, 2]
    centre_xy = mesh.bounds.mean(axis=0)[:2]
    bite_r = half_width * _u(rng, *style.radius_frac)
    flat = style.flat
    depth_frac = _u(rng, 0.35, 0.7)
    azimuth = _u(rng, 0.0, 2.0 * math.pi)
    distance = half_width + bite_r * (1.0 - 2.0 * depth_frac)
    if flat:
        cutter = cylinder(bite_r, (hi - lo) * 3.0, config.bite_segments)
        cutter.apply_translation([0.0, 0.0, lo - (hi - lo)])
        bite_z = 0.5 * (lo + hi)
    else:
        cutter = ellipsoid((bite_r, bite_r, bite_r * 1.3), config.bite_segments, config.bite_segments // 2)
        bite_z = 0.5 * (lo + hi) + (hi - lo) * _u(rng, -0.15, 0.15)
        cutter.apply_translation([0.0, 0.0, bite_z])
    cutter.apply_translation(
        [centre_xy[0] + distance * math.cos(azimuth), centre_xy[1] + distance * math.sin(azimuth), 0.0]
    )
    params = {
        "bite": True,
        "bite_radius_frac": bite_r / half_width,
        "bite_depth_frac": depth_frac,
        "bite_azimuth_deg": math.degrees(azimuth),
    }
    return _subtract(mesh, cutter), params


@_generator("apple")
def _apple(rng, size, size_dim, config):
    params = {
        "aspect": _u(rng, 0.80, 0.98),
        "shoulder": _u(rng, 0.0, 0.12),
        "top_dimple": _u(rng, 0.10, 0.22),
        "bottom_dimple": _u(rng, 0.04, 0.12),
        "dimple_width": _u(rng, 0.28, 0.40),
        "noise_amplitude": _u(rng, 0.015, 0.04),
    }
    mesh = _round_fruit(rng, _nominal_length(size, size_dim) / 2.0, config, **params)
    return mesh, params, BiteStyle(radius_frac=(0.28, 0.42), flat=False)


@_generator("orange")
def _orange(rng, size, size_dim, config):
    params = {
        "aspect": _u(rng, 0.88, 1.0),
        "shoulder": 0.0,
        "top_dimple": _u(rng, 0.01, 0.04),
        "bottom_dimple": _u(rng, 0.01, 0.05),
        "dimple_width": 0.25,
        "noise_amplitude": _u(rng, 0.01, 0.025),
    }
    return _round_fruit(rng, _nominal_length(size, size_dim) / 2.0, config, **params), params, None


@_generator("lemon")
def _lemon(rng, size, size_dim, config):
    length = _nominal_length(size, size_dim)
    params = {
        "width_ratio": _u(rng, 0.66, 0.82),
        "tip_top": _u(rng, 0.10, 0.22),  # nipple at the blossom end, fraction of the half-length
        "tip_bottom": _u(rng, 0.03, 0.10),
        "tip_width": _u(rng, 0.18, 0.28),  # polar angle (radians) over which a tip rises
        "noise_amplitude": _u(rng, 0.01, 0.03),
    }
    theta = np.pi * np.arange(config.rings + 1) / config.rings
    tips = params["tip_top"] * np.exp(-((theta / params["tip_width"]) ** 2)) + params["tip_bottom"] * np.exp(
        -(((np.pi - theta) / params["tip_width"]) ** 2)
    )
    radii = 0.5 * length * params["width_ratio"] * np.sin(theta)
    heights = 0.5 * length * np.cos(theta) * (1.0 + tips) / (1.0 + params["tip_top"])
    radii[0] = radii[-1] = 0.0
    mesh = _rotate_axis_z_to_x(lathe(radii[::-1], heights[::-1], config.segments))
    return _lumpy(mesh, rng, params["noise_amplitude"], config), params, None


@_generator("egg")
def _egg(rng, size, size_dim, config):
    """Hügelschäffer egg profile: an ellipse whose widest point is shifted towards the blunt end."""
    length = _nominal_length(size, size_dim)
    params = {
        "shape_index": _u(rng, 0.72, 0.80),  # breadth / length, as poultry science measures it
        "asymmetry": _u(rng, 0.03, 0.09),  # shift of the widest section, fraction of length
        "noise_amplitude": _u(rng, 0.003, 0.01),
    }
    breadth, shift = params["shape_index"] * length, params["asymmetry"] * length
    theta = np.pi * np.arange(config.rings + 1) / config.rings
    x = -0.5 * length * np.cos(theta)
    radii = (
        0.5
        * breadth
        * np.sqrt(np.clip(length**2 - 4.0 * x**2, 0.0, None) / (length**2 + 8.0 * shift * x + 4.0 * shift**2))
    )
    radii[0] = radii[-1] = 0.0
    mesh = _rotate_axis_z_to_x(lathe(radii, x, config.segments))
    return _lumpy(mesh, rng, params["noise_amplitude"], config), params, None


@_generator("banana")
def _banana(rng, size, size_dim, config):
    """A tube swept along a circular arc in the plate's plane, tapering to closed ends, with ridges."""
    length = _nominal_length(size, size_dim)
    params = {
        "bend_deg": _u(rng, 35.0, 75.0),
        "thickness_ratio": _u(rng, 0.19, 0.25),  # max diameter / chord length
        "taper_power": _u(rng, 0.45, 0.7),
        "stem_taper": _u(rng, 0.1, 0.3),  # how much thinner the stem half is
        "ridges": int(rng.integers(4, 6)),
        "ridge_amplitude": _u(rng, 0.03, 0.07),
        "noise_amplitude": _u(rng, 0.01, 0.03),
    }
    bend = math.radians(params["bend_deg"])
    arc_radius = 0.5 * length / math.sin(bend / 2.0)
    s = 0.5 * (1.0 - np.cos(np.pi * np.arange(1, config.banana_rings + 1) / (config.banana_rings + 1)))
    beta = bend * (s - 0.5)
    centre = np.column_stack([arc_radius * np.sin(beta), arc_radius * np.cos(beta), np.zeros_like(s)])
    normal = np.column_stack([np.sin(beta), np.cos(beta), np.zeros_like(s)])
    up = np.array([0.0, 0.0, 1.0])
    max_radius = 0.5 * params["thickness_ratio"] * length
    taper = np.sin(np.pi * s) ** params["taper_power"] * (1.0 - params["stem_taper"] * (1.0 - s) ** 3)
    phi = 2.0 * np.pi * np.arange(config.banana_segments) / config.banana_segments
    ridge = 1.0 + params["ridge_amplitude"] * np.cos(params["ridges"] * phi)
    radius = max_radius * taper[:, None] * ridge[None, :]
    rings = centre[:, None, :] + radius[..., None] * (
        np.cos(phi)[None, :, None] * normal[:, None, :] + np.sin(phi)[None, :, None] * up
    )
    ends = [
        np.array([arc_radius * math.sin(b), arc_radius * math.cos(b), 0.0]) for b in (-bend / 2.0, bend / 2.0)
    ]
    mesh = _closed_tube(rings, ends[0], ends[1])
    return _lumpy(mesh, rng, params["noise_amplitude"], config, mesh.bounds.mean(axis=0)), params, None


def _loaf_outline(
    width: float, height: float, dome_frac: float, corner_frac: float, points: int
) -> np.ndarray:
    """Sandwich-loaf slice outline (K, 2): a rounded rectangle under an elliptical dome, centred."""
    half_w, dome_h = width / 2.0, dome_frac * height
    corner = corner_frac * width
    body_top = height - dome_h
    path = []
    for angle in np.linspace(-math.pi / 2.0, 0.0, 6):  # bottom-right corner
        path.append((half_w - corner + corner * math.cos(angle), corner + corner * math.sin(angle)))
    for angle in np.linspace(0.0, math.pi, 24):  # dome
        path.append((half_w * math.cos(angle), body_top + dome_h * math.sin(angle)))
    for angle in np.linspace(math.pi, 1.5 * math.pi, 6):  # bottom-left corner
        path.append((-half_w + corner + corner * math.cos(angle), corner + corner * math.sin(angle)))
    outline = _resample_closed(np.array(path), points)
    return outline - np.array([0.0, height / 2.0])


def _resample_closed(path: np.ndarray, points: int) -> np.ndarray:
    """Resample a closed polyline to ``points`` vertices evenly spaced along its length."""
    closed = np.vstack([path, path[:1]])
    steps = np.linalg.norm(np.diff(closed, axis=0), axis=1)
    keep = np.concatenate([[True], steps > 1e-12])
    closed = closed[keep]
    arc = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(closed, axis=0), axis=1))])
    targets = np.linspace(0.0, arc[-1], points, endpoint=False)
    return np.column_stack([np.interp(targets, arc, closed[:, 0]), np.interp(targets, arc, closed[:, 1])])


def _sector_outline(radius: float, angle: float, points: int) -> np.ndarray:
    """A circular sector (K, 2) with its tip at the origin, recentred on its centroid."""
    arc_angles = np.linspace(-angle / 2.0, angle / 2.0, max(points - 1, 8))
    path = np.vstack(
        [[0.0, 0.0], np.column_stack([radius * np.cos(arc_angles), radius * np.sin(arc_angles)])]
    )
    outline = _resample_closed(path, points)
    centroid_x = 4.0 * radius * math.sin(angle / 2.0) / (3.0 * angle)
    return outline - np.array([centroid_x, 0.0])


@_generator("bread_slice")
def _bread_slice(rng, size, size_dim, config):
    params = {
        "height_ratio": _u(rng, 0.85, 1.15),  # slice face height / width
        "dome_frac": _u(rng, 0.15, 0.35),
        "corner_frac": _u(rng, 0.06, 0.14),
        "thickness_ratio": _u(rng, 0.09, 0.16),  # thickness / width
        "chamfer_frac": _u(rng, 0.15, 0.3),  # of the thickness
        "noise_amplitude": _u(rng, 0.01, 0.03),
    }
    width = 0.1
    outline = _loaf_outline(
        width,
        width * params["height_ratio"],
        params["dome_frac"],
        params["corner_frac"],
        config.slab_outline_points,
    )
    thickness = width * params["thickness_ratio"]
    mesh = slab(outline, thickness, params["chamfer_frac"] * thickness)
    return _lumpy(mesh, rng, params["noise_amplitude"], config), params, None


def _wedge(rng, config: ShapeConfig, angle_deg: tuple[float, float], height_ratio: tuple[float, float]):
    params = {
        "angle_deg": _u(rng, *angle_deg),
        "height_ratio": _u(rng, *height_ratio),  # height / radius
        "chamfer_frac": _u(rng, 0.03, 0.08),  # of the height
        "noise_amplitude": _u(rng, 0.005, 0.02),
    }
    radius = 0.1
    outline = _sector_outline(radius, math.radians(params["angle_deg"]), config.slab_outline_points)
    height = radius * params["height_ratio"]
    mesh = slab(outline, height, params["chamfer_frac"] * height)
    return _lumpy(mesh, rng, params["noise_amplitude"], config), params


@_generator("cake_slice")
def _cake_slice(rng, size, size_dim, config):
    mesh, params = _wedge(rng, config, angle_deg=(28.0, 60.0), height_ratio=(0.45, 0.9))
    return mesh, params, None


@_generator("cheese")
def _cheese(rng, size, size_dim, config):
    """A block (rounded box) or a wedge cut from a wheel."""
    if rng.uniform() < 0.5:
        mesh, params = _wedge(rng, config, angle_deg=(20.0, 50.0), height_ratio=(0.25, 0.6))
        return mesh, {"variant": "wedge", **params}, None
    extents = (1.0, _u(rng, 0.4, 1.0), _u(rng, 0.2, 0.7))
    params = {
        "variant": "block",
        "width_ratio": extents[1],
        "height_ratio": extents[2],
        "round_frac": _u(rng, 0.03, 0.08),  # of the smallest extent
    }
    mesh = box(tuple(0.05 * e for e in extents), radius=0.05 * params["round_frac"] * min(extents))
    mesh.apply_translation([0.0, 0.0, -mesh.bounds[0, 2]])
    return mesh, params, None


@_generator("bagel")
def _bagel(rng, size, size_dim, config):
    outer_r = _nominal_length(size, size_dim) / 2.0
    params = {
        "hole_ratio": _u(rng, 0.15, 0.35),  # hole diameter / outer diameter
        "tube_flatness": _u(rng, 0.7, 1.0),  # tube height / tube width
        "noise_amplitude": _u(rng, 0.02, 0.05),
    }
    tube_r = outer_r * (1.0 - params["hole_ratio"]) / 2.0
    major_r = outer_r - tube_r
    noise = SmoothNoise(rng, params["noise_amplitude"], config.noise_terms, config.noise_frequency)
    u = 2.0 * np.pi * np.arange(config.torus_major_segments) / config.torus_major_segments
    v = 2.0 * np.pi * np.arange(config.torus_minor_segments) / config.torus_minor_segments
    uu, vv = np.meshgrid(u, v, indexing="ij")
    directions = np.stack([np.cos(uu), np.sin(uu), 0.5 * np.sin(vv)], axis=-1).reshape(-1, 3)
    tube_scale = (1.0 + noise(directions)).reshape(uu.shape)
    mesh = torus(
        major_r,
        tube_r,
        tube_r * params["tube_flatness"],
        config.torus_major_segments,
        config.torus_minor_segments,
        tube_scale,
    )
    return mesh, params, None


@_generator("muffin")
def _muffin(rng, size, size_dim, config):
    """A fluted, flaring paper-cup base under an overhanging dome."""
    top_r = _nominal_length(size, size_dim) / 2.0
    params = {
        "base_frac": _u(rng, 0.60, 0.75),  # cup bottom radius / top radius
        "cup_top_frac": _u(rng, 0.80, 0.90),
        "cup_height_frac": _u(rng, 0.6, 0.9),
        "dome_height_frac": _u(rng, 0.45, 0.8),
        "pleats": int(rng.integers(12, 17)),
        "pleat_amplitude": _u(rng, 0.01, 0.025),
        "noise_amplitude": _u(rng, 0.02, 0.05),
    }
    cup_h = params["cup_height_frac"] * top_r
    lip = 0.08 * top_r
    dome_h = params["dome_height_frac"] * top_r
    wall = np.linspace(0.0, 1.0, 6)
    dome = np.linspace(0.0, math.pi / 2.0, 12)[:-1]
    radii = np.concatenate(
        [
            [0.0],
            top_r * (params["base_frac"] + wall * (params["cup_top_frac"] - params["base_frac"])),
            top_r * np.cos(dome),
            [0.0],
        ]
    )
    heights = np.concatenate(
        [[0.0], cup_h * wall, cup_h + lip + dome_h * np.sin(dome), [cup_h + lip + dome_h]]
    )
    phi = 2.0 * np.pi * np.arange(config.segments) / config.segments
    ring_scale = np.ones((len(radii) - 2, config.segments))
    ring_scale[: len(wall)] += params["pleat_amplitude"] * np.cos(params["pleats"] * phi)[None, :]
    mesh = lathe(radii, heights, config.segments, ring_scale)
    return _lumpy(mesh, rng, params["noise_amplitude"], config), params, None


@_generator("cookie")
def _cookie(rng, size, size_dim, config):
    """A flat disk with a fully rounded rim and a slight dome; sometimes bitten."""
    radius = _nominal_length(size, size_dim) / 2.0
    thickness = _u(rng, 0.008, 0.015) if size_dim != "volume" else radius * _u(rng, 0.2, 0.45)
    params = {
        "thickness_m": thickness,
        "dome_frac": _u(rng, 0.0, 0.15),
        "noise_amplitude": _u(rng, 0.02, 0.05),
    }
    edge_r = thickness / 2.0
    rim = np.linspace(-math.pi / 2.0, math.pi / 2.0, 9)
    top = np.linspace(1.0, 0.0, 6)[1:-1]
    radii = np.concatenate([[0.0], (radius - edge_r) + edge_r * np.cos(rim), (radius - edge_r) * top, [0.0]])
    top_height = thickness * (1.0 + params["dome_frac"] * (1.0 - top**2))
    heights = np.concatenate(
        [[0.0], edge_r + edge_r * np.sin(rim), top_height, [thickness * (1.0 + params["dome_frac"])]]
    )
    mesh = lathe(radii, heights, config.segments)
    return _lumpy(mesh, rng, params["noise_amplitude"], config), params, BiteStyle(radius_frac=(0.18, 0.3), flat=True)


@_generator("sushi_roll")
def _sushi_roll(rng, size, size_dim, config):
    """A hand-rolled cylinder piece standing on its cut face."""
    radius = _nominal_length(size, size_dim) / 2.0
    height = _u(rng, 0.018, 0.028) if size_dim != "volume" else 2.0 * radius * _u(rng, 0.5, 0.9)
    params = {
        "height_m": height,
        "ellipticity": _u(rng, 0.9, 1.0),
        "edge_round_frac": _u(rng, 0.04, 0.1),  # of the radius
        "noise_amplitude": _u(rng, 0.015, 0.04),
    }
    fillet = params["edge_round_frac"] * radius
    arc = np.linspace(0.0, math.pi / 2.0, 4)
    radii = np.concatenate(
        [[0.0], radius - fillet + fillet * np.sin(arc), radius - fillet + fillet * np.cos(arc), [0.0]]
    )
    heights = np.concatenate(
        [[0.0], fillet - fillet * np.cos(arc), height - fillet + fillet * np.sin(arc), [height]]
    )
    mesh = lathe(radii, heights, config.segments)
    mesh.apply_scale([1.0, params["ellipticity"], 1.0])
    return _lumpy(mesh, rng, params["noise_amplitude"], config), params, None


@_generator("potato")
def _potato(rng, size, size_dim, config):
    """A lumpy ellipsoid lying on its flattest side (long axis along x)."""
    params = {
        "width_ratio": _u(rng, 0.55, 0.85),  # middle / long semi-axis
        "height_ratio": _u(rng, 0.7, 0.95),  # short / middle semi-axis
        "noise_amplitude": _u(rng, 0.05, 0.10),
    }
    long_r = 0.5 * _nominal_length(size, size_dim)
    mid_r = long_r * params["width_ratio"]
    mesh = ellipsoid((long_r, mid_r, mid_r * params["height_ratio"]), config.segments, config.rings)
    return _lumpy(mesh, rng, params["noise_amplitude"], config), params, None


@_generator("rice_mound")
def _rice_mound(rng, size, size_dim, config):
    """A scooped dome of rice: a lumpy spherical cap on the plate."""
    params = {
        "height_ratio": _u(rng, 0.4, 0.8),  # height / base radius
        "ellipticity": _u(rng, 0.8, 1.0),
        "noise_amplitude": _u(rng, 0.03, 0.07),
    }
    base_r = _nominal_length(size, size_dim)
    mesh = spherical_cap(base_r, base_r * params["height_ratio"], config.segments)
    mesh.apply_scale([1.0, params["ellipticity"], 1.0])
    return _lumpy(mesh, rng, params["noise_amplitude"], config), params, None


def _union(parts: list[trimesh.Trimesh]) -> trimesh.Trimesh:
    """Boolean union of overlapping watertight parts with manifold3d: one solid whose volume is the
    union's, not the sum of the parts'."""
    solids = [_to_manifold(p) for p in parts]
    for solid in solids:
        if solid.status() != manifold3d.Error.NoError:  # else the union would drop the part silently
            raise RuntimeError(f"manifold3d refused a part: {solid.status()}")
    mesh = _from_manifold(manifold3d.Manifold.batch_boolean(solids, manifold3d.OpType.Add))
    bodies = mesh.split(only_watertight=False)
    if len(bodies) > 1:
        # Where parts barely touch or close a pocket the union also has slivers of no volume and
        # inward-facing void shells: keep the outward shells, the solid a photo and a scale see.
        mesh = trimesh.util.concatenate([b for b in bodies if b.volume > 1e-3 * mesh.volume])
    return mesh


def _berry_layout(
    rng: np.random.Generator,
    radii: np.ndarray,
    heights: np.ndarray,
    overlap: float,
    spread: float,
    on_top: int,
) -> np.ndarray:
    """Centres (n, 3) of berries in a low heap: a connected layer on the plate, then ``on_top`` berries
    dropped into its hollows.

    ``radii`` are the berries' smallest semi-axes and ``heights`` their half-heights as they lie.
    Every berry is pressed ``overlap`` (a fraction of the touching distance) into one it rests
    against, so that the union is one solid; the layer grows towards an oval ``spread`` times as
    long (x) as wide.
    """
    n, tries = len(radii), 12
    centres = np.zeros((n, 3))
    centres[0, 2] = heights[0]
    for i in range(1, n - on_top):
        parents = rng.integers(0, i, tries)
        angles = rng.uniform(0.0, 2.0 * math.pi, tries)
        reach = (radii[i] + radii[parents]) * (1.0 - overlap)
        xy = centres[parents, :2] + reach[:, None] * np.column_stack([np.cos(angles), np.sin(angles)])
        gaps = np.linalg.norm(xy[:, None, :] - centres[None, :i, :2], axis=2)
        # Pressed no deeper than twice the overlap into any other berry of the layer.
        crowding = np.clip((radii[i] + radii[:i]) * (1.0 - 2.0 * overlap) - gaps, 0.0, None).sum(axis=1)
        compactness = (xy[:, 0] / spread) ** 2 + xy[:, 1] ** 2
        fits = crowding == 0
        best = int(np.argmin(np.where(fits, compactness, np.inf))) if fits.any() else int(np.argmin(crowding))
        centres[i] = (*xy[best], heights[i])
    for i in range(n - on_top, n):
        # Over the midpoint of a layer berry and its nearest neighbour (a hollow), the lowest of a few.
        base = rng.integers(0, n - on_top, tries)
        apart = np.linalg.norm(centres[base, None, :2] - centres[None, : n - on_top, :2], axis=2)
        apart[np.arange(tries), base] = np.inf
        nearest = np.argmin(apart, axis=1) if n - on_top > 1 else base
        xy = 0.5 * (centres[base, :2] + centres[nearest, :2]) + rng.normal(0.0, 0.15 * radii[i], (tries, 2))
        reach = (radii[i] + radii[:i]) * (1.0 - overlap)
        gaps = np.linalg.norm(xy[:, None, :] - centres[None, :i, :2], axis=2)
        # The height at which it rests on each berry below it (pressed ``overlap`` in).
        lift = centres[None, :i, 2] + np.sqrt(np.clip(reach**2 - gaps**2, 0.0, None))
        lift = np.where(gaps < reach, lift, -np.inf)
        rest = np.maximum(lift.max(axis=1), heights[i])
        best = int(np.argmin(rest))
        centres[i] = (*xy[best], rest[best])
    return centres


@_generator("grape")
def _grape(rng, size, size_dim, config):
    """A small bunch lying on the plate (no stalk): slightly oval berries in a low heap, unioned."""
    params = {
        "berry_diameter_m": _u(rng, 0.017, 0.023),  # mean, before sizing; each berry +-12%
        "elongation": _u(rng, 1.0, 1.15),  # largest long / short semi-axis of a berry
        "overlap": _u(rng, 0.05, 0.1),  # how far berries press into each other
        "spread_ratio": _u(rng, 1.0, 1.8),  # bunch length / width on the plate
        "top_fraction": _u(rng, 0.2, 0.4),  # of the berries, lying on the others
    }
    bunch_m3 = _nominal_length(size, size_dim) ** 3 * (1.0 if size_dim == "volume" else 0.3)
    berry_m3 = sphere_volume(params["berry_diameter_m"] / 2.0)
    # As many berries as the drawn volume holds, within a small bunch's count.
    n = int(np.clip(round(bunch_m3 / berry_m3), 8, 34))
    params["berries"] = n
    radii = params["berry_diameter_m"] / 2.0 * rng.uniform(0.88, 1.12, n)
    stretch = rng.uniform(1.0, params["elongation"], n)
    yaw, tilt = rng.uniform(0.0, 2.0 * math.pi, n), rng.uniform(-0.4, 0.4, n)
    # Half-height of each berry as it lies: its long axis (x) tilted by ``tilt`` out of the plate.
    heights = radii * np.sqrt((stretch * np.sin(tilt)) ** 2 + np.cos(tilt) ** 2)
    on_top = int(round(params["top_fraction"] * n))
    # Coarser berries in bigger bunches keep the union within max_faces (its seams add ~80%).
    segments = int(np.clip(math.sqrt(0.35 * config.max_faces / n), 10, config.segments)) // 2 * 2
    # A faceted berry reaches only this far along its short axes (its facets' planes): the reach that
    # makes neighbours overlap.
    inscribed = math.cos(math.pi / segments) ** 2
    layout = (params["overlap"], params["spread_ratio"], on_top)
    centres = _berry_layout(rng, radii * inscribed, heights, *layout)
    # One unit sphere, stretched, turned and moved per berry (cheaper than a mesh built for each).
    template = ellipsoid((1.0, 1.0, 1.0), segments, segments // 2)
    berries = []
    for i in range(n):
        turn = trimesh.transformations.rotation_matrix(yaw[i], [0.0, 0.0, 1.0]) @ (
            trimesh.transformations.rotation_matrix(tilt[i], [0.0, 1.0, 0.0])
        )
        axes = radii[i] * np.array([stretch[i], 1.0, 1.0])
        vertices = (template.vertices * axes) @ turn[:3, :3].T + centres[i]
        berries.append(trimesh.Trimesh(vertices, template.faces, process=False))
    return _union(berries), params, None


def _twisted_strand(
    t: np.ndarray, axis_yz: np.ndarray, radius: np.ndarray, x: np.ndarray, segments: int, lumps: SmoothNoise
) -> trimesh.Trimesh:
    """One strand swept along x: rings in the planes x = const around centres ``axis_yz`` (R, 2).

    A ring is the strand's oblique section, an ellipse ``radius`` across and longer along the way the
    strand leans, so the strand keeps its thickness on a steep helix; planar rings at distinct x
    cannot cross each other, however tight the twist.
    """
    lean = np.column_stack([np.gradient(axis_yz[:, 0], x), np.gradient(axis_yz[:, 1], x)])
    slope = np.linalg.norm(lean, axis=1)
    # (a strand straight along x has no lean: its ellipse then is a circle, any way round)
    along = np.where(slope[:, None] > 1e-12, lean / np.maximum(slope, 1e-12)[:, None], [1.0, 0.0])
    across = np.column_stack([-along[:, 1], along[:, 0]])
    phi = 2.0 * np.pi * np.arange(segments) / segments
    # Lumps: a few along the strand (3 units along half its length), varying around it.
    along_t = 3.0 * (2.0 * t[:, None] - 1.0)
    directions = np.stack(np.broadcast_arrays(along_t, np.cos(phi), np.sin(phi)), axis=-1)
    r = radius[1:-1, None] * (1.0 + lumps(directions[1:-1].reshape(-1, 3)).reshape(len(t) - 2, segments))
    offset = (
        np.cos(phi)[None, :, None] * across[1:-1, None, :]
        + (np.sin(phi)[None, :] * np.sqrt(1.0 + slope[1:-1, None] ** 2))[..., None] * along[1:-1, None, :]
    ) * r[..., None]
    yz = axis_yz[1:-1, None, :] + offset
    rings = np.concatenate([np.broadcast_to(x[1:-1, None, None], (len(t) - 2, segments, 1)), yz], axis=-1)
    poles = [np.array([x[k], *axis_yz[k]]) for k in (0, -1)]
    return _closed_tube(rings, poles[0], poles[1])


@_generator("fried_dough_twist")
def _fried_dough_twist(rng, size, size_dim, config):
    """Chinese mahua: two or three dough strands twisted around each other along x, pinched together
    at the tips, unioned into one solid."""
    strands = int(rng.integers(2, 4))
    params = {
        "strands": strands,
        "turns": _u(rng, 1.5, 3.0),  # full twists over the length
        # strand axis off the twist's axis / strand radius: close enough that the strands merge
        "helix_ratio": _u(rng, 0.6, 0.85) if strands == 2 else _u(rng, 0.75, 1.0),
        "end_pinch": _u(rng, 0.25, 0.5),  # that offset at the tips, as a fraction of the middle's
        "end_power": _u(rng, 3.0, 5.0),  # higher: blunter tips
        "bow_frac": _u(rng, -0.04, 0.04),  # sideways sag / length
        "noise_amplitude": _u(rng, 0.02, 0.05),
    }
    if size_dim == "volume":
        # ~10 cm long at 30 mL to ~20 cm at 150 mL (length ~ V^0.43); the strands' girth makes up the rest.
        length = 0.1 * (size / 30.0) ** 0.43 * _u(rng, 0.9, 1.1)
        strand_r = math.sqrt(size / ML_PER_CUBIC_METRE / (strands * math.pi * length))
    else:
        length = _nominal_length(size, size_dim)
        strand_r = length * _u(rng, 0.04, 0.06)
    params.update(length_m=length, strand_radius_m=strand_r)
    rings = config.banana_rings + 8
    segments = config.banana_segments - 2 * strands
    # Rings crowd at the tips, where the strands round off (half cosine, half even spacing).
    i = np.arange(rings + 2) / (rings + 1)
    t = 0.25 * (1.0 - np.cos(np.pi * i)) + 0.5 * i
    u = 2.0 * t - 1.0
    x = length * u / 2.0
    profile = np.clip(1.0 - np.abs(u) ** params["end_power"], 0.0, None) ** (1.0 / params["end_power"])
    helix_r = params["helix_ratio"] * strand_r * (params["end_pinch"] + (1.0 - params["end_pinch"]) * profile)
    bow = params["bow_frac"] * length * (1.0 - u**2)
    parts = []
    for k in range(strands):
        psi = 2.0 * np.pi * (params["turns"] * t + k / strands)
        axis_yz = np.column_stack([bow + helix_r * np.cos(psi), helix_r * np.sin(psi)])
        lumps = SmoothNoise(rng, params["noise_amplitude"], config.noise_terms, config.noise_frequency)
        parts.append(_twisted_strand(t, axis_yz, strand_r * profile, x, segments, lumps))
    return _union(parts), params, None


# --------------------------------------------------------------------------- public face


def available_generators() -> list[str]:
    """Names usable in the ``generator`` column of the food table."""
    return sorted(_GENERATORS)


def measure_size(mesh: trimesh.Trimesh, size_dim: str) -> float:
    """Measure a mesh the way its category's size is defined.

    diameter: widest horizontal bounding-box extent (m); length: longest extent (m);
    volume: enclosed volume (mL).
    """
    extents = mesh.extents
    if size_dim == "diameter":
        return float(max(extents[0], extents[1]))
    if size_dim == "length":
        return float(extents.max())
    if size_dim == "volume":
        return float(mesh.volume * ML_PER_CUBIC_METRE)
    raise ConfigError(f"unknown size_dim {size_dim!r}; expected diameter, length or volume")


def make_food_mesh(
    spec: FoodSpec,
    rng: np.random.Generator,
    size: float | None = None,
    config: ShapeConfig = DEFAULT_SHAPE_CONFIG,
) -> FoodMesh:
    """Generate one item of ``spec``'s category at true scale (metres; size in size_dim units).

    Draws the size log-uniformly from the spec's range unless ``size`` is given, then the
    shape parameters; the result is deterministic given the rng state.
    """
    generate = _GENERATORS.get(spec.generator)
    if generate is None:
        raise ConfigError(
            f"category {spec.category!r}: unknown generator {spec.generator!r}; known: {', '.join(available_generators())}"
        )
    if size is None:
        size = sample_size(spec, rng)
    if not (math.isfinite(size) and size > 0):
        raise ValueError(f"category {spec.category!r}: size must be positive, got {size!r}")
    mesh, params, bite_style = generate(rng, float(size), spec.size_dim, config)
    measured = measure_size(mesh, spec.size_dim)
    scale = size / measured
    if spec.size_dim == "volume":
        scale = scale ** (1.0 / 3.0)
    mesh.apply_scale(scale)
    if bite_style is not None:
        # Bitten after sizing: the size is that of the whole item, the volume that of what is left.
        mesh, bite_params = _side_bite(rng, mesh, config, bite_style)
        params = {**params, **bite_params}
    centre = mesh.bounds.mean(axis=0)
    mesh.apply_translation([-centre[0], -centre[1], -mesh.bounds[0, 2]])
    _check_solid(mesh, spec.category, config)
    params = {key: _plain(value) for key, value in params.items()}
    params["generator"] = spec.generator
    params["rescale"] = float(scale)
    return FoodMesh(
        mesh=mesh,
        size=float(size),
        volume_ml=float(mesh.volume * ML_PER_CUBIC_METRE),
        extents_m=np.asarray(mesh.extents, float).copy(),
        params=params,
    )


def typical_volume_ml(spec: FoodSpec, seeds: int = 5) -> float:
    """The volume (mL) of a category's mid-range item: what a dietitian without a tool writes down.

    The middle of ``size_min..size_max``; a length or diameter is turned into a volume through
    the category's shape at that size (mean over ``seeds`` seeded shapes).
    """
    middle = (spec.size_min + spec.size_max) / 2.0
    if spec.size_dim == "volume":
        return float(middle)
    if not spec.generator:
        raise ConfigError(
            f"category {spec.category!r}: a {spec.size_dim} range needs a generator to give a volume; "
            "give the range in mL (size_dim volume)"
        )
    whole = replace(DEFAULT_SHAPE_CONFIG, bite_probability=0.0)  # a typical portion is uneaten
    volumes = [
        make_food_mesh(spec, np.random.default_rng(seed), size=middle, config=whole).volume_ml for seed in range(seeds)
    ]
    return float(np.mean(volumes))


def _check_solid(mesh: trimesh.Trimesh, category: str, config: ShapeConfig) -> None:
    if not (mesh.is_watertight and mesh.is_winding_consistent and mesh.volume > 0):
        raise RuntimeError(f"category {category!r}: generated mesh is not a closed, outward-facing solid")
    if len(mesh.faces) > config.max_faces:
        raise RuntimeError(
            f"category {category!r}: {len(mesh.faces)} faces exceeds max_faces={config.max_faces}"
        )


def _plain(value: Any) -> Any:
    """Turn numpy scalars into Python ones so params serialise to JSON."""
    if isinstance(value, np.generic):
        return value.item()
    return value
