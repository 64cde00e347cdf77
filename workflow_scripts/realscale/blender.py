"""Small helpers around ``bpy`` (Blender 5.0 imported as a Python module).

Everything here runs inside the calling process: one ``import bpy``, then many
renders, so Blender's start-up is paid once per job rather than once per view.

Masks are made by a second, cheap Cycles render (:func:`render_label_masks`):
every labelled object gets a flat emission colour, everything else black, one
sample per pixel with a near-zero pixel filter and no bounces. This needs no
compositor (whose Python API changed in Blender 5.0: ``scene.node_tree`` is
gone) and no multilayer-EXR reader, so it is robust across versions.
"""

from __future__ import annotations

import contextlib
import os
import sys
import tempfile
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Iterator, Mapping, Sequence

import numpy as np
from PIL import Image

from .errors import InputError
from .optional import optional_import

# A pixel filter this narrow makes each pixel one point sample: hard mask edges.
POINT_FILTER_WIDTH_PX = 0.01
WORLD_UP = (0.0, 0.0, 1.0)


def import_bpy():
    """Blender's Python module, imported when a render stage first needs it (the renders' light
    readers, such as :func:`render.read_views`, share this package), with a clear error if it is missing."""
    return optional_import("bpy", "the render stages need Blender as a module: pip install bpy==5.0.1", ImportError)


@contextlib.contextmanager
def quiet_stdout(enabled: bool = True) -> Iterator[None]:
    """Silence Blender's C-level per-render chatter (``Fra:1 Mem ...``) on fd 1."""
    if not enabled:
        yield
        return
    sys.stdout.flush()
    saved = os.dup(1)
    devnull = os.open(os.devnull, os.O_WRONLY)
    try:
        os.dup2(devnull, 1)
        yield
    finally:
        os.dup2(saved, 1)
        os.close(saved)
        os.close(devnull)


def reset_scene():
    """Load factory settings with an empty scene, so no state leaks between meshes; return the scene."""
    bpy = import_bpy()
    with quiet_stdout():
        bpy.ops.wm.read_factory_settings(use_empty=True)
    return bpy.context.scene


def fresh_cycles_scene(settings, seed: int, size: tuple[int, int] | None = None, **look):
    """:func:`reset_scene`, then :func:`configure_cycles` from ``settings``' samples, denoise, threads
    and max_bounces, at ``size`` (width, height; square ``settings.resolution`` by default);
    ``look`` passes the other options (background, view transform)."""
    reset_scene()
    configure_cycles(
        resolution=size or settings.resolution,
        samples=settings.samples,
        denoise=settings.denoise,
        seed=seed,
        threads=settings.threads,
        max_bounces=settings.max_bounces,
        **look,
    )


def configure_cycles(
    resolution: int | tuple[int, int],
    samples: int,
    denoise: bool,
    seed: int,
    threads: int,
    background: tuple[float, float, float] | None = (0.05, 0.05, 0.05),
    background_strength: float = 1.0,
    film_transparent: bool = False,
    max_bounces: int = 4,
    view_transform: str = "Standard",
    filter_width_px: float = 1.5,
):
    """Set the scene to deterministic CPU Cycles: fixed seed, fixed sample count, fixed threads.

    ``background`` is the world colour (linear RGB) that also lights the scene;
    ``threads`` <= 0 lets Blender pick (not recommended: results may then vary
    with the machine when denoising).
    """
    bpy = import_bpy()
    scene = bpy.context.scene
    width, height = (resolution, resolution) if isinstance(resolution, int) else resolution
    _configure_output(scene.render, width, height, film_transparent, threads)
    _configure_sampling(scene.cycles, samples, denoise, seed, max_bounces, filter_width_px)

    scene.view_settings.view_transform = view_transform
    scene.view_settings.look = "None"
    scene.view_settings.exposure = 0.0
    scene.view_settings.gamma = 1.0

    if background is not None:
        set_world_color(background, background_strength)
    return scene


def _configure_output(render, width: int, height: int, film_transparent: bool, threads: int) -> None:
    """The engine, image size, threads and scratch PNG format of :func:`configure_cycles`."""
    render.engine = "CYCLES"
    render.resolution_x, render.resolution_y = int(width), int(height)
    render.resolution_percentage = 100
    render.film_transparent = film_transparent
    render.use_persistent_data = True  # keep BVH/shaders between renders of one session
    render.use_compositing = False
    render.use_sequencer = False
    if threads > 0:
        render.threads_mode = "FIXED"
        render.threads = int(threads)
    else:
        render.threads_mode = "AUTO"
    image = render.image_settings
    image.file_format = "PNG"
    image.color_mode = "RGBA"
    image.color_depth = "8"
    image.compression = 0  # the PNG is a scratch file, read straight back


def _configure_sampling(
    cycles, samples: int, denoise: bool, seed: int, max_bounces: int, filter_width_px: float
) -> None:
    """The fixed CPU sampling, seed, denoiser, bounces and pixel filter of :func:`configure_cycles`."""
    cycles.device = "CPU"
    cycles.samples = int(samples)
    cycles.use_adaptive_sampling = False  # fixed sample count: same work for every pixel
    cycles.use_light_tree = False  # with a sun and a world light the tree only costs (~10% of a render)
    cycles.seed = int(seed) % (2**31)
    cycles.use_animated_seed = False
    cycles.use_denoising = bool(denoise)
    if denoise:
        cycles.denoiser = "OPENIMAGEDENOISE"
        cycles.denoising_input_passes = "RGB_ALBEDO_NORMAL"
        cycles.denoising_prefilter = "FAST"
    cycles.max_bounces = max_bounces
    cycles.diffuse_bounces = min(max_bounces, 2)
    cycles.glossy_bounces = min(max_bounces, 2)
    cycles.transmission_bounces = min(max_bounces, 2)
    cycles.transparent_max_bounces = min(max_bounces, 4)
    cycles.volume_bounces = 0
    cycles.caustics_reflective = False
    cycles.caustics_refractive = False
    cycles.filter_width = filter_width_px
    cycles.use_auto_tile = False


def nodes_on(datablock) -> None:
    """Make sure a material/world has its node tree (always true in Blender 5.0, where
    ``use_nodes`` is deprecated and merely setting it warns)."""
    if datablock.node_tree is None:
        datablock.use_nodes = True


def set_world_color(color: Sequence[float], strength: float = 1.0) -> None:
    """Give the scene a uniform world background (linear RGB) of ``strength``."""
    bpy = import_bpy()
    scene = bpy.context.scene
    world = scene.world or bpy.data.worlds.new("World")
    scene.world = world
    nodes_on(world)
    background = world.node_tree.nodes.get("Background")
    if background is None:
        world.node_tree.nodes.clear()
        background = world.node_tree.nodes.new("ShaderNodeBackground")
        output = world.node_tree.nodes.new("ShaderNodeOutputWorld")
        world.node_tree.links.new(background.outputs["Background"], output.inputs["Surface"])
    background.inputs["Color"].default_value = (*[float(c) for c in color[:3]], 1.0)
    background.inputs["Strength"].default_value = float(strength)


def add_trimesh(vertices: np.ndarray, faces: np.ndarray, name: str, smooth: bool = True):
    """Link a new object built from (V, 3) float vertices and (F, 3) int faces; return it.

    Uses ``foreach_set`` on a fresh mesh datablock (no file importers, no
    per-vertex Python loop).
    """
    bpy = import_bpy()
    vertices = np.ascontiguousarray(vertices, dtype=np.float32).reshape(-1, 3)
    faces = np.ascontiguousarray(faces, dtype=np.int32).reshape(-1, 3)
    mesh = bpy.data.meshes.new(name)
    mesh.vertices.add(len(vertices))
    mesh.vertices.foreach_set("co", vertices.ravel())
    mesh.loops.add(faces.size)
    mesh.loops.foreach_set("vertex_index", faces.ravel())
    mesh.polygons.add(len(faces))
    mesh.polygons.foreach_set("loop_start", np.arange(0, faces.size, 3, dtype=np.int32))
    # loop_total is derived from loop_start in Blender >= 4.0 (read-only there).
    mesh.polygons.foreach_set("use_smooth", np.full(len(faces), bool(smooth)))
    mesh.update(calc_edges=True)
    mesh.validate(clean_customdata=False)
    obj = bpy.data.objects.new(name, mesh)
    bpy.context.scene.collection.objects.link(obj)
    return obj


def srgb_to_linear(srgb: np.ndarray) -> np.ndarray:
    """sRGB values in [0, 1] to linear light (IEC 61966-2-1), as Blender's colour attributes hold them."""
    srgb = np.asarray(srgb, dtype=np.float64)
    return np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)


def add_vertex_colours(obj, rgba: np.ndarray, name: str = "colour") -> str:
    """Give ``obj``'s mesh a per-vertex colour attribute from (V, 4) uint8 sRGB ``rgba``; its name."""
    rgba = np.asarray(rgba, dtype=np.float64) / 255.0
    linear = np.column_stack([srgb_to_linear(rgba[:, :3]), rgba[:, 3]]).astype(np.float32)
    attribute = obj.data.color_attributes.new(name, "FLOAT_COLOR", "POINT")
    attribute.data.foreach_set("color", linear.ravel())
    return attribute.name


def assign_material(obj, material) -> None:
    """Make ``material`` the only material of ``obj``."""
    obj.data.materials.clear()
    obj.data.materials.append(material)


def look_at_rotation(position: Sequence[float], target: Sequence[float], up: Sequence[float] = WORLD_UP) -> np.ndarray:
    """World rotation matrix (3x3) for a Blender camera/light at ``position`` aiming at ``target``.

    Blender cameras look down their local -Z with local +Y up; when the view
    is parallel to ``up`` a fallback up axis (+Y) is used.
    """
    position = np.asarray(position, dtype=float)
    forward = np.asarray(target, dtype=float) - position
    norm = np.linalg.norm(forward)
    if norm < 1e-12:
        raise ValueError("camera position equals its target")
    forward /= norm
    up_vec = np.asarray(up, dtype=float)
    if abs(float(np.dot(forward, up_vec))) > 1.0 - 1e-9:
        up_vec = np.array([0.0, 1.0, 0.0])
    right = np.cross(forward, up_vec)
    right /= np.linalg.norm(right)
    true_up = np.cross(right, forward)
    return np.column_stack([right, true_up, -forward])


def look_at(obj, position: Sequence[float], target: Sequence[float], up: Sequence[float] = WORLD_UP) -> None:
    """Place ``obj`` (camera or light) at ``position`` (metres) aiming its -Z at ``target``."""
    mathutils = optional_import("mathutils", "mathutils ships with bpy: pip install bpy==5.0.1", ImportError)
    matrix = mathutils.Matrix(look_at_rotation(position, target, up).tolist()).to_4x4()
    matrix.translation = mathutils.Vector([float(v) for v in position])
    obj.matrix_world = matrix


def add_camera(focal_mm: float, sensor_mm: float, name: str = "Camera"):
    """Add a perspective camera with a horizontal sensor fit and make it the scene camera."""
    bpy = import_bpy()
    data = bpy.data.cameras.new(name)
    data.lens = float(focal_mm)
    data.sensor_width = float(sensor_mm)
    data.sensor_fit = "HORIZONTAL"
    data.clip_start = 0.01
    data.clip_end = 100.0
    obj = bpy.data.objects.new(name, data)
    bpy.context.scene.collection.objects.link(obj)
    bpy.context.scene.camera = obj
    return obj


@dataclass(frozen=True)
class Intrinsics:
    """Pinhole intrinsics in pixels (principal point at the image centre)."""

    fx: float
    fy: float
    cx: float
    cy: float
    width: int
    height: int

    def as_dict(self) -> dict[str, float]:
        return {"fx": self.fx, "fy": self.fy, "cx": self.cx, "cy": self.cy, "width": self.width, "height": self.height}


def pinhole_intrinsics(focal_mm: float, sensor_mm: float, width: int, height: int) -> Intrinsics:
    """Pixel intrinsics of a horizontally fitted sensor with square pixels."""
    fx = focal_mm / sensor_mm * width
    return Intrinsics(fx=fx, fy=fx, cx=width / 2.0, cy=height / 2.0, width=int(width), height=int(height))


def project_points(points: np.ndarray, camera_matrix_world: np.ndarray, intrinsics: Intrinsics) -> np.ndarray:
    """Project (N, 3) world points (metres) to (N, 2) pixel coordinates (x right, y down)."""
    rotation = np.asarray(camera_matrix_world)[:3, :3]
    translation = np.asarray(camera_matrix_world)[:3, 3]
    local = (np.asarray(points, dtype=float) - translation) @ rotation  # world -> camera frame
    depth = -local[:, 2]
    x = intrinsics.cx + intrinsics.fx * local[:, 0] / depth
    y = intrinsics.cy - intrinsics.fy * local[:, 1] / depth
    return np.column_stack([x, y])


def render_rgba(scratch_dir: str | os.PathLike, quiet: bool = True) -> np.ndarray:
    """Render the scene camera and return an (H, W, 4) uint8 array (straight alpha)."""
    bpy = import_bpy()
    scene = bpy.context.scene
    target = Path(scratch_dir) / "render.png"
    scene.render.filepath = str(target)
    with quiet_stdout(quiet):
        bpy.ops.render.render(write_still=True)
    with Image.open(target) as image:
        array = np.asarray(image.convert("RGBA")).copy()
    target.unlink()
    return array


@contextlib.contextmanager
def scratch_directory(near: str | os.PathLike | None = None) -> Iterator[Path]:
    """A temp directory for Blender's own PNG writes (removed afterwards)."""
    with tempfile.TemporaryDirectory(prefix=".bpy-scratch-", dir=near) as name:
        yield Path(name)


def _emission_material(name: str, color: Sequence[float]):
    bpy = import_bpy()
    material = bpy.data.materials.new(name)
    nodes_on(material)
    nodes = material.node_tree.nodes
    nodes.clear()
    emission = nodes.new("ShaderNodeEmission")
    emission.inputs["Color"].default_value = (*[float(c) for c in color[:3]], 1.0)
    emission.inputs["Strength"].default_value = 1.0
    output = nodes.new("ShaderNodeOutputMaterial")
    material.node_tree.links.new(emission.outputs["Emission"], output.inputs["Surface"])
    return material


# Flat colours for up to three labelled objects; the channel picks the label.
_LABEL_COLORS = ((1.0, 0.0, 0.0), (0.0, 1.0, 0.0), (0.0, 0.0, 1.0))

# The mask pass's render settings: (part of the scene, attribute, value); saved, set and
# restored in this order.
_MASK_PASS_SETTINGS = (
    ("cycles", "samples", 1),
    ("cycles", "use_denoising", False),
    ("cycles", "max_bounces", 0),
    ("cycles", "filter_width", POINT_FILTER_WIDTH_PX),
    ("view_settings", "view_transform", "Standard"),
    ("render", "film_transparent", False),
)


def render_label_masks(labelled: Mapping[str, Any], scratch_dir: str | os.PathLike) -> dict[str, np.ndarray]:
    """Render visible-pixel masks (bool, H x W) for up to three named objects in one cheap pass.

    Each labelled object is drawn as a flat emission colour, all other objects
    as black, lights hidden, world black, one point sample per pixel. Occlusion
    is respected: a label covers only the pixels where that object is in front.
    The scene's materials, lights and render settings are restored afterwards.
    """
    bpy = import_bpy()
    if len(labelled) > len(_LABEL_COLORS):
        raise ValueError(f"at most {len(_LABEL_COLORS)} labelled objects per mask pass")
    scene = bpy.context.scene
    saved_settings = [getattr(getattr(scene, part), name) for part, name, _ in _MASK_PASS_SETTINGS]
    black = _emission_material("mask_black", (0.0, 0.0, 0.0))
    label_materials = {
        label: _emission_material(f"mask_{label}", color) for label, color in zip(labelled, _LABEL_COLORS)
    }
    label_of = {obj.name: label for label, obj in labelled.items()}
    saved_materials: dict[str, list] = {}
    hidden_lights = []
    world = scene.world
    saved_world = world.node_tree.nodes["Background"].inputs["Strength"].default_value if world else None
    try:
        _paint_labels(scene, label_of, label_materials, black, saved_materials, hidden_lights)
        if world is not None:
            world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.0
        _set_render_settings(scene, [value for _, _, value in _MASK_PASS_SETTINGS])
        rgba = render_rgba(scratch_dir)
    finally:
        _unpaint_labels(scene, saved_materials, hidden_lights)
        if world is not None and saved_world is not None:
            world.node_tree.nodes["Background"].inputs["Strength"].default_value = saved_world
        _set_render_settings(scene, saved_settings)
        for material in [black, *label_materials.values()]:
            bpy.data.materials.remove(material)
    return {label: rgba[..., channel] > 127 for channel, label in enumerate(labelled)}


def _set_render_settings(scene, values: Sequence) -> None:
    """Set the :data:`_MASK_PASS_SETTINGS` attributes, in order, to ``values``."""
    for (part, name, _), value in zip(_MASK_PASS_SETTINGS, values):
        setattr(getattr(scene, part), name, value)


def _paint_labels(scene, label_of, label_materials, black, saved_materials: dict, hidden_lights: list) -> None:
    """Give every mesh its label's material (``black`` where it has none) and hide the lit lights.

    What is changed is noted in ``saved_materials`` and ``hidden_lights`` as it goes, so that
    :func:`_unpaint_labels` undoes a part done before a failure.
    """
    for obj in scene.objects:
        if obj.type == "MESH":
            saved_materials[obj.name] = list(obj.data.materials)
            label = label_of.get(obj.name)
            assign_material(obj, label_materials[label] if label else black)
        elif obj.type == "LIGHT" and not obj.hide_render:
            obj.hide_render = True
            hidden_lights.append(obj)


def _unpaint_labels(scene, saved_materials: dict, hidden_lights: list) -> None:
    """Put back the materials and lights that :func:`_paint_labels` changed."""
    for name, materials in saved_materials.items():
        obj = scene.objects[name]
        obj.data.materials.clear()
        for material in materials:
            obj.data.materials.append(material)
    for obj in hidden_lights:
        obj.hide_render = False


def check_mesh_arrays(vertices: np.ndarray, faces: np.ndarray, name: str) -> tuple[np.ndarray, np.ndarray]:
    """Validate mesh arrays; raise InputError naming ``name`` if empty or malformed."""
    vertices = np.asarray(vertices, dtype=np.float64)
    faces = np.asarray(faces)
    if vertices.size == 0 or faces.size == 0:
        raise InputError(f"mesh {name} is empty ({len(vertices)} vertices, {len(faces)} faces)", path=name)
    if vertices.ndim != 2 or vertices.shape[1] != 3 or faces.ndim != 2 or faces.shape[1] != 3:
        raise InputError(
            f"mesh {name} has vertices {vertices.shape} and faces {faces.shape}; expected (V, 3) and (F, 3)",
            path=name,
        )
    if not np.all(np.isfinite(vertices)):
        raise InputError(f"mesh {name} has non-finite vertex coordinates", path=name)
    if faces.min() < 0 or faces.max() >= len(vertices):
        raise InputError(f"mesh {name} has face indices outside its {len(vertices)} vertices", path=name)
    return vertices, faces.astype(np.int64)
