"""The paper's multi-view render rig: views of a canonical mesh from a sphere of cameras.

The views are grey by default (``render.colour: grey``); ``mesh`` paints the mesh's own vertex
colours (a silhouette reconstruction's photo colours, a scan's texture) with the same material,
and a mesh without colour stays grey.

Meshes arrive normalized to a unit bounding sphere centred at the origin, so
the camera distance and focal length are fixed in those canonical units: the
apparent size of a render then says nothing about real size, only shape.

View order (see :func:`camera_rig`) is chosen so that an evenly strided index
subset is also even in angle: the paper renders 75 views and uses 25 at
inference, and ``subsample_views(views, 25)`` keeps every azimuth step with
the elevations taking turns.
"""

from __future__ import annotations

import math
import os
import shutil
import tempfile
import time
from dataclasses import asdict, dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from . import blender
from .errors import ConfigError, InputError
from .io import read_coloured_triangle_ply, read_json, save_image, write_json

Log = Callable[[str], None]

#: render.colour: the paper's grey material for every mesh, or the mesh's own colours where it has them.
COLOURS = ("grey", "mesh")


@dataclass(frozen=True)
class RenderSettings:
    """Settings of the multi-view rig (canonical units: the mesh fits a unit sphere)."""

    elevations_deg: tuple[float, ...] = (-45.0, 0.0, 45.0)  # from the XY plane
    n_views: int = 15
    resolution: int = 224  # pixels, square
    samples: int = 8
    denoise: bool = False
    engine: str = "CYCLES"  # CPU Cycles; the only engine that renders headless without a GPU
    background_grey: float = 0.5  # 0..1, composited behind the object
    mesh_grey: float = 0.5  # base colour of the neutral material (linear)
    ambient: float = 0.25  # world light strength, so the far side is not black
    key_light_strength: float = 2.5  # sun riding with the camera, W/m^2
    camera_distance: float = 3.0  # canonical units (unit-sphere radii)
    focal_mm: float = 45.0  # with a 36 mm sensor: 43.6 deg field, the unit sphere fills ~90%
    sensor_mm: float = 36.0
    max_bounces: int = 1  # one bounce: concavities get fill light; more costs ~20% for no visible gain
    seed: int = 0
    contact_sheet: bool = True
    threads: int = 1
    blank_alpha_threshold: int = 8  # alpha (0..255) above which a pixel counts as object
    colour: str = "grey"  # one of COLOURS


@dataclass(frozen=True)
class View:
    """One camera of the rig: angles in degrees, elevation from the XY plane."""

    index: int
    elevation_deg: float
    azimuth_deg: float


def views_per_elevation(n_views: int, n_elevations: int) -> list[int]:
    """Split ``n_views`` over the elevations; a remainder goes to the middle elevations first.

    The middle (equatorial) rings get the extra views because they see the
    most of a resting object; e.g. 16 over 3 gives [5, 6, 5].
    """
    if n_elevations <= 0:
        raise ConfigError("render.elevations_deg must list at least one elevation")
    if n_views < n_elevations:
        raise ConfigError(f"render.n_views={n_views} must be at least the {n_elevations} elevations")
    counts = [n_views // n_elevations] * n_elevations
    centre = (n_elevations - 1) / 2.0
    by_centrality = sorted(range(n_elevations), key=lambda e: (abs(e - centre), e))
    for e in by_centrality[: n_views % n_elevations]:
        counts[e] += 1
    return counts


def camera_rig(elevations_deg: Sequence[float], n_views: int) -> list[View]:
    """Cameras at each elevation with evenly spaced azimuths (0, 360/K, ...), in a stride-friendly order.

    View ``i`` of ring ``e`` at azimuth step ``k`` is ordered by ``(k / K_e,
    (e - k) mod E)``: azimuth sweeps round once while the rings take turns, so
    every evenly strided index subset is spread in both angles.
    """
    elevations = [float(e) for e in elevations_deg]
    counts = views_per_elevation(int(n_views), len(elevations))
    n_rings = len(elevations)
    cells = []
    for ring, (elevation, count) in enumerate(zip(elevations, counts)):
        for step in range(count):
            key = (step / count, (ring - step) % n_rings)
            cells.append((key, elevation, 360.0 * step / count))
    cells.sort(key=lambda cell: cell[0])
    return [View(index=i, elevation_deg=el, azimuth_deg=az) for i, (_, el, az) in enumerate(cells)]


def camera_position(view: View, distance: float) -> np.ndarray:
    """Camera centre (3,) on the sphere of radius ``distance`` around the origin."""
    elevation = math.radians(view.elevation_deg)
    azimuth = math.radians(view.azimuth_deg)
    return np.array(
        [
            distance * math.cos(elevation) * math.cos(azimuth),
            distance * math.cos(elevation) * math.sin(azimuth),
            distance * math.sin(elevation),
        ]
    )


def subsample_views(views: Sequence[View], m: int) -> list[View]:
    """An evenly strided subset of ``m`` views (indices round(j * N / m)); keeps their indices."""
    n = len(views)
    if m <= 0:
        raise ConfigError(f"number of inference views must be positive, got {m}")
    if m >= n:
        return list(views)
    return [views[int(math.floor(j * n / m))] for j in range(m)]


def view_filename(view: View, n_views: int) -> str:
    """File name that encodes index, elevation and azimuth, e.g. ``view_03_e+45_a014.4.png``."""
    width = max(2, len(str(n_views - 1)))
    return f"view_{view.index:0{width}d}_e{view.elevation_deg:+03.0f}_a{view.azimuth_deg:05.1f}.png"


def _grey_material(grey: float):
    bpy = blender.import_bpy()
    material = bpy.data.materials.new("neutral_grey")
    blender.nodes_on(material)
    bsdf = material.node_tree.nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (grey, grey, grey, 1.0)
    bsdf.inputs["Roughness"].default_value = 0.7
    return material


def _colour_material(attribute: str):
    """The grey material's BSDF with its base colour read from the mesh's colour ``attribute``."""
    material = _grey_material(0.5)
    material.name = "mesh_colour"
    tree = material.node_tree
    node = tree.nodes.new("ShaderNodeVertexColor")
    node.layer_name = attribute
    tree.links.new(node.outputs["Color"], tree.nodes["Principled BSDF"].inputs["Base Color"])
    return material


def _setup_rig_scene(vertices: np.ndarray, faces: np.ndarray, settings: RenderSettings, colours: np.ndarray | None = None):
    """Build the rig's scene in the current bpy session (``colours``, RGBA per vertex, paint the
    mesh under ``colour: mesh``); return the camera."""
    bpy = blender.import_bpy()
    if settings.engine.upper() != "CYCLES":
        raise ConfigError(f"render.engine={settings.engine!r}: only CYCLES (CPU) is supported")
    blender.fresh_cycles_scene(
        settings, settings.seed, background=(1.0, 1.0, 1.0), background_strength=settings.ambient, film_transparent=True
    )
    obj = blender.add_trimesh(vertices, faces, "object", smooth=True)
    if settings.colour == "mesh" and colours is not None:
        blender.assign_material(obj, _colour_material(blender.add_vertex_colours(obj, colours)))
    else:
        blender.assign_material(obj, _grey_material(settings.mesh_grey))
    camera = blender.add_camera(settings.focal_mm, settings.sensor_mm)
    sun_data = bpy.data.lights.new("key", "SUN")
    sun_data.energy = settings.key_light_strength
    sun_data.angle = math.radians(10.0)
    sun = bpy.data.objects.new("key", sun_data)
    bpy.context.scene.collection.objects.link(sun)
    # The key light rides with the camera, up and to the left, so every view is lit alike.
    sun.parent = camera
    sun.rotation_euler = (math.radians(-35.0), math.radians(-45.0), 0.0)
    return camera


def _composite_on_grey(rgba: np.ndarray, grey: float) -> np.ndarray:
    """Straight-alpha RGBA -> RGB over a flat grey background (uint8)."""
    alpha = rgba[..., 3:4].astype(np.float32) / 255.0
    background = np.float32(round(grey * 255.0))
    rgb = rgba[..., :3].astype(np.float32) * alpha + background * (1.0 - alpha)
    return np.clip(np.rint(rgb), 0, 255).astype(np.uint8)


def contact_sheet(images: Sequence[np.ndarray], columns: int | None = None, grey: float = 0.5) -> np.ndarray:
    """Tile equally sized RGB images into one grid (row-major, in view order)."""
    count = len(images)
    columns = columns or math.ceil(math.sqrt(count))
    rows = math.ceil(count / columns)
    height, width = images[0].shape[:2]
    sheet = np.full((rows * height, columns * width, 3), round(grey * 255), dtype=np.uint8)
    for i, image in enumerate(images):
        r, c = divmod(i, columns)
        sheet[r * height : (r + 1) * height, c * width : (c + 1) * width] = image
    return sheet


def render_views(
    vertices: np.ndarray,
    faces: np.ndarray,
    out_dir: str | os.PathLike,
    settings: RenderSettings = RenderSettings(),
    log: Callable[[str], None] = print,
    mesh_name: str | None = None,
    colours: np.ndarray | None = None,
) -> list[View]:
    """Render every rig view of one canonical mesh in one bpy session into ``out_dir``.

    ``colours`` (RGBA (V, 4) uint8, sRGB) paint the mesh where ``settings.colour`` is ``mesh``.

    Writes ``view_XX_e{elev}_a{azim}.png`` (RGB over the grey background),
    ``views.json`` (ordered views with their files) and, if asked,
    ``contact.png``. The directory appears only when complete: the views are
    rendered into a temp directory beside it, then renamed into place.
    Raises InputError naming the mesh when it is empty or every view is blank.
    """
    out_dir = Path(out_dir)
    name = mesh_name or str(out_dir)
    vertices, faces = blender.check_mesh_arrays(vertices, faces, name)
    colours = _checked_colours(colours, len(vertices), name)
    views = camera_rig(settings.elevations_deg, settings.n_views)
    out_dir.parent.mkdir(parents=True, exist_ok=True)
    _remove_stale_temps(out_dir)
    tmp_dir = Path(tempfile.mkdtemp(prefix=f".{out_dir.name}.", suffix=".tmp", dir=out_dir.parent))
    try:
        camera = _setup_rig_scene(vertices, faces, settings, colours)
        records, images, any_object = [], [], False
        started = time.perf_counter()
        with blender.scratch_directory(tmp_dir) as scratch:
            for done, view in enumerate(views, start=1):
                view_started = time.perf_counter()
                blender.look_at(camera, camera_position(view, settings.camera_distance), (0.0, 0.0, 0.0))
                rgba = blender.render_rgba(scratch)
                any_object |= bool((rgba[..., 3] > settings.blank_alpha_threshold).any())
                rgb = _composite_on_grey(rgba, settings.background_grey)
                filename = view_filename(view, len(views))
                save_image(tmp_dir / filename, rgb)
                images.append(rgb)
                records.append({**asdict(view), "file": filename})
                log(f"view {done}/{len(views)} done in {time.perf_counter() - view_started:.3f} s")
        if not any_object:
            raise InputError(
                f"mesh {name} rendered blank in all {len(views)} views (is it centred on the origin "
                f"and within the unit sphere?)",
                path=name,
            )
        write_json(tmp_dir / "views.json", records)
        if settings.contact_sheet:
            save_image(tmp_dir / "contact.png", contact_sheet(images, grey=settings.background_grey))
        elapsed = time.perf_counter() - started
        log(f"rendered {len(views)} views of {name} in {elapsed:.2f} s ({elapsed / len(views):.3f} s/view)")
        _replace_directory(tmp_dir, out_dir)
    except BaseException:
        shutil.rmtree(tmp_dir, ignore_errors=True)
        raise
    return views


def _checked_colours(colours: np.ndarray | None, n_vertices: int, name: str) -> np.ndarray | None:
    """RGBA (V, 4) uint8 colours, refused when they are not one per vertex."""
    if colours is None:
        return None
    colours = np.asarray(colours)
    if colours.ndim != 2 or colours.shape[0] != n_vertices or colours.shape[1] not in (3, 4):
        raise InputError(f"mesh {name} has colours of shape {colours.shape} for {n_vertices} vertices", path=name)
    if colours.shape[1] == 3:
        colours = np.column_stack([colours, np.full(n_vertices, 255)])
    return colours.astype(np.uint8)


def _remove_stale_temps(out_dir: Path) -> None:
    """Delete half-rendered temp directories of ``out_dir`` left by a killed run.

    Snakemake runs one job per output at a time, so any sibling temp of this target is stale.
    """
    for pattern in (f".{out_dir.name}.*.tmp", f".{out_dir.name}.old-*"):
        for stale in out_dir.parent.glob(pattern):
            shutil.rmtree(stale, ignore_errors=True)


def _replace_directory(source: Path, destination: Path) -> None:
    """Move a finished directory onto ``destination``, replacing an older one."""
    if destination.exists():
        old = destination.with_name(f".{destination.name}.old-{os.getpid()}")
        os.replace(destination, old)
        os.replace(source, destination)
        shutil.rmtree(old, ignore_errors=True)
    else:
        os.replace(source, destination)


def read_views(out_dir: str | os.PathLike) -> list[dict]:
    """Read ``views.json`` of a render directory (list of index/elevation/azimuth/file)."""
    return read_json(Path(out_dir) / "views.json", what="render index")


# --------------------------------------------------------------------------- from config


def render_settings(render_config: Mapping, threads: int = 1):
    """RenderSettings from the ``render`` config section."""
    colour = str(render_config.get("colour", "grey"))
    if colour not in COLOURS:
        raise ConfigError(f"render.colour={colour!r}: must be one of {list(COLOURS)}")
    return RenderSettings(
        colour=colour,
        elevations_deg=tuple(float(e) for e in render_config["elevations_deg"]),
        n_views=int(render_config["views"]),
        resolution=int(render_config["resolution"]),
        samples=int(render_config["samples"]),
        background_grey=float(render_config["background"]),
        contact_sheet=bool(render_config["contact_sheet"]),
        threads=threads,
    )


def render_mesh_views(mesh_path: str, out_dir: str, render_config: Mapping, threads: int = 1, log: Log = print):
    """Render the rig views of one canonical mesh into ``out_dir``."""
    arrays = read_coloured_triangle_ply(mesh_path)  # the workflow's own PLY, without trimesh's import
    if arrays is None:
        from .mesh import load_mesh, vertex_colours  # deferred: trimesh (~1.2 s), for any other mesh file

        mesh = load_mesh(mesh_path)
        arrays = np.asarray(mesh.vertices), np.asarray(mesh.faces), vertex_colours(mesh)
    vertices, faces, colours = arrays
    settings = render_settings(render_config, threads)
    return render_views(vertices, faces, out_dir, settings, log=log, mesh_name=str(mesh_path), colours=colours)


def inference_view_indices(render_config: Mapping, m: int) -> np.ndarray:
    """Indices (in views.json order) of the m views averaged at inference: an even subsample of the rig."""
    rig = camera_rig(tuple(render_config["elevations_deg"]), int(render_config["views"]))
    if m > len(rig):
        raise InputError(f"predict.views = {m} but only {len(rig)} views are rendered (render.views)")
    return np.array([view.index for view in subsample_views(rig, m)], dtype=np.int64)
