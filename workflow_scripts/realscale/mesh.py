"""Mesh loading, hygiene, volume and the canonical frame.

The canonical frame: a mesh is centred at its bounding-box centre and scaled so
that its farthest vertex lies at distance 1 (a unit bounding sphere).
``V_recon`` everywhere in the workflow is the enclosed volume in these
canonical units (canonical units^3); the Real-Scale Module predicts
``v = V_gt / V_recon``.

:func:`clean_mesh` records what it had to do in ``mesh.metadata[REPAIR_KEY]``:
``"none"``, ``"holes_filled"`` or ``"voxel_remesh"`` (the surface could not be
closed, so it was replaced by a voxelized closed volume).

Colour travels with a mesh as RGBA vertex colours (uint8): :func:`vertex_colours` reads them
from vertex or face colours, or samples a UV texture at the vertices, and the repairs here hand
them on to the vertices they make (each takes the colour of the nearest source vertex).
"""

from __future__ import annotations

import math
import os
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import trimesh
from PIL import Image
from scipy import ndimage
from scipy.spatial import cKDTree
from skimage import measure

from .errors import InputError
from .io import atomic_path, nonempty_file

REPAIR_KEY = "realscale_repair"
REPAIR_NONE = "none"
REPAIR_HOLES = "holes_filled"
REPAIR_VOXEL = "voxel_remesh"


@dataclass(frozen=True)
class MeshConfig:
    """Defaults for mesh hygiene."""

    max_hole_edges: int = 64  # boundary loops up to this many edges are capped
    voxel_resolution: int = 64  # voxels along the longest side in the fallback
    min_flood_fill_share: float = 0.25  # flood fill below this share of the axis vote = leaky
    closing_iterations: int = 2  # voxel dilate/erode steps that seal small gaps
    min_flatness: float = 1e-4  # smallest/largest bbox side below this = no volume
    min_relative_volume: float = 1e-6  # volume / bbox volume below this = no volume


DEFAULT_MESH_CONFIG = MeshConfig()


def load_mesh(path: str | os.PathLike) -> trimesh.Trimesh:
    """Load any trimesh format (ply, obj, glb, stl, off); scenes are concatenated in world space."""
    path = nonempty_file(path, "mesh file")
    try:
        loaded = trimesh.load(path, process=False)
    except Exception as exc:  # trimesh raises many types on garbage input
        raise InputError(f"cannot read mesh {path}: {type(exc).__name__}: {exc}", path=path) from exc
    if isinstance(loaded, trimesh.Scene):
        parts = [g for g in loaded.dump() if isinstance(g, trimesh.Trimesh) and len(g.faces)]
        if not parts:
            raise InputError(f"mesh file {path} holds no triangles", path=path)
        loaded = trimesh.util.concatenate(parts)
    if not isinstance(loaded, trimesh.Trimesh) or len(loaded.faces) == 0:
        raise InputError(f"mesh file {path} holds no triangles", path=path)
    if not np.all(np.isfinite(loaded.vertices)):
        raise InputError(f"mesh file {path} has NaN or Inf vertices", path=path)
    return loaded


def vertex_colours(mesh: trimesh.Trimesh) -> np.ndarray | None:
    """(V, 4) uint8 RGBA per vertex: the mesh's vertex or face colours, or its UV texture sampled at
    the vertices; None for a mesh without colour (a texture without an image counts as none)."""
    visual = mesh.visual
    if visual.kind in ("vertex", "face"):
        return np.asarray(visual.vertex_colors, np.uint8)
    if visual.kind == "texture" and _texture_image(visual.material) is not None:
        return np.asarray(visual.to_color().vertex_colors, np.uint8)
    return None


def _texture_image(material):
    """The colour image of a trimesh material (OBJ's map_Kd, glTF's base colour), or None.

    UVs without a material get trimesh's placeholder (a 2 x 2 image of its default grey): no texture.
    """
    image = getattr(material, "image", None) or getattr(material, "baseColorTexture", None)
    if image is None or image.size == (2, 2) and np.array_equal(np.asarray(image), _PLACEHOLDER):
        return None
    return image


#: What trimesh gives UVs that come without a material.
_PLACEHOLDER = np.asarray(trimesh.visual.material.color_image())


def with_texture(mesh: trimesh.Trimesh, image_path: str | os.PathLike) -> trimesh.Trimesh:
    """``mesh`` with its UVs textured by ``image_path`` (a scan's texture named beside it, e.g. the
    ``texture`` column of meshes_csv); unchanged when it has no UVs or already has an image."""
    visual = mesh.visual
    uv = getattr(visual, "uv", None)
    if uv is None or len(uv) != len(mesh.vertices) or _texture_image(getattr(visual, "material", None)) is not None:
        return mesh
    path = nonempty_file(image_path, "texture")
    try:
        with Image.open(path) as opened:
            image = opened.convert("RGB")
    except Exception as exc:  # PIL raises many types on garbage input
        raise InputError(f"cannot read texture {path}: {type(exc).__name__}: {exc}", path=path) from exc
    textured = mesh.copy()
    textured.visual = trimesh.visual.TextureVisuals(uv=np.asarray(uv), image=image)
    return textured


def carry_colours(source_vertices: np.ndarray, colours: np.ndarray | None, target: trimesh.Trimesh) -> trimesh.Trimesh:
    """Give ``target`` the colour of its nearest source vertex (same coordinates); nothing when ``colours`` is None."""
    if colours is None or len(target.vertices) == 0:
        return target
    _, nearest = cKDTree(np.asarray(source_vertices, float)).query(np.asarray(target.vertices, float))
    target.visual = trimesh.visual.ColorVisuals(target, vertex_colors=np.asarray(colours, np.uint8)[nearest])
    return target


def open_edge_count(mesh: trimesh.Trimesh) -> int:
    """Edges that only one face uses: 0 for a closed mesh."""
    return len(trimesh.grouping.group_rows(mesh.edges_sorted, require_count=1))


def save_mesh(mesh: trimesh.Trimesh, path: str | os.PathLike) -> None:
    """Write ``mesh`` atomically; the format follows the extension (pipeline meshes are .ply)."""
    path = Path(path)
    with atomic_path(path) as tmp:
        mesh.export(tmp, file_type=path.suffix.lstrip(".").lower() or "ply")


def clean_mesh(
    mesh: trimesh.Trimesh,
    max_hole_edges: int = DEFAULT_MESH_CONFIG.max_hole_edges,
    config: MeshConfig = DEFAULT_MESH_CONFIG,
) -> trimesh.Trimesh:
    """Return a closed, consistently wound copy of ``mesh``.

    Merges duplicate vertices, drops degenerate and repeated faces, fixes winding
    and normals, caps boundary loops of at most ``max_hole_edges`` edges, and if
    the result is still not watertight replaces it with a voxelized closed volume.
    """
    colours = vertex_colours(mesh)
    out = _cleaned(mesh, max_hole_edges, config)
    return carry_colours(mesh.vertices, colours, out)


def _cleaned(mesh: trimesh.Trimesh, max_hole_edges: int, config: MeshConfig) -> trimesh.Trimesh:
    """:func:`clean_mesh` on the geometry alone (the copy carries no colour)."""
    out = trimesh.Trimesh(vertices=np.asarray(mesh.vertices, float), faces=np.asarray(mesh.faces), process=False)
    out.merge_vertices()
    out.update_faces(out.nondegenerate_faces())
    out.update_faces(out.unique_faces())
    out.remove_unreferenced_vertices()
    if len(out.faces) == 0:
        out.metadata[REPAIR_KEY] = REPAIR_NONE
        return out
    trimesh.repair.fix_normals(out)
    repair = REPAIR_NONE
    if not out.is_watertight:
        if _cap_holes(out, max_hole_edges):
            repair = REPAIR_HOLES
            trimesh.repair.fix_normals(out)
    if not (out.is_watertight and out.is_winding_consistent):
        out = voxel_closed_mesh(out, config)
        repair = REPAIR_VOXEL
    elif out.volume < 0:
        out.invert()
    out.metadata[REPAIR_KEY] = repair
    return out


def _boundary_loops(mesh: trimesh.Trimesh) -> list[list[int]]:
    """Boundary loops as vertex lists, each directed the way its faces traverse it."""
    edges = mesh.edges  # directed, per face
    key = np.sort(edges, axis=1)
    _, inverse, counts = np.unique(key, axis=0, return_inverse=True, return_counts=True)
    boundary = edges[counts[inverse.ravel()] == 1]
    successor: dict[int, int] = {}
    for start, end in boundary:
        if start in successor:  # a vertex where two loops touch: not a simple hole
            return []
        successor[int(start)] = int(end)
    loops, seen = [], set()
    for start in successor:
        if start in seen:
            continue
        loop, vertex = [], start
        while vertex not in seen:
            seen.add(vertex)
            loop.append(vertex)
            vertex = successor.get(vertex, -1)
            if vertex == -1:
                return []
        loops.append(loop)
    return loops


def boundary_loops(mesh: trimesh.Trimesh) -> list[list[int]]:
    """Open boundary loops of ``mesh`` (vertex indices in face order); [] if closed or not simple."""
    return _boundary_loops(mesh)


def _cap_holes(mesh: trimesh.Trimesh, max_hole_edges: int) -> bool:
    """Cap each boundary loop of <= ``max_hole_edges`` edges with a fan from its centroid."""
    loops = [loop for loop in _boundary_loops(mesh) if 3 <= len(loop) <= max_hole_edges]
    if not loops:
        return False
    vertices = [np.asarray(mesh.vertices)]
    faces = [np.asarray(mesh.faces)]
    next_index = len(mesh.vertices)
    for loop in loops:
        ring = np.asarray(loop)
        vertices.append(mesh.vertices[ring].mean(axis=0, keepdims=True))
        # The cap must traverse each boundary edge opposite to the face that owns it.
        faces.append(np.column_stack([np.roll(ring, -1), ring, np.full(len(ring), next_index)]))
        next_index += 1
    mesh.vertices = np.vstack(vertices)
    mesh.faces = np.vstack(faces)
    return True


def _filled_voxels(mesh: trimesh.Trimesh, config: MeshConfig) -> tuple[np.ndarray, np.ndarray, float, np.ndarray]:
    """Voxelize, seal small gaps and fill; return (filled, surface, pitch, origin of voxel 0).

    A flood fill from outside is exact for a closed surface. When a large hole lets
    the flood in (almost nothing gets filled), a voxel counts as inside if surface
    voxels enclose it on both sides along at least two of the three axes.
    """
    pitch = float(mesh.extents.max()) / config.voxel_resolution
    surface_grid = mesh.voxelized(pitch)
    pad = config.closing_iterations + 1
    surface = np.pad(surface_grid.matrix, pad)
    sealed = ndimage.binary_closing(surface, iterations=config.closing_iterations) | surface
    filled = ndimage.binary_fill_holes(sealed)
    voted = _axis_vote_fill(surface)
    if (filled & ~surface).sum() < config.min_flood_fill_share * (voted & ~surface).sum():
        filled = voted
    origin = surface_grid.transform[:3, 3] - pad * pitch
    return filled, surface, pitch, origin


def _axis_vote_fill(surface: np.ndarray) -> np.ndarray:
    """Voxels with surface on both sides along >= 2 axes, plus the surface itself."""
    votes = np.zeros(surface.shape, dtype=np.int8)
    for axis in range(3):
        before = np.maximum.accumulate(surface, axis=axis)
        after = np.flip(np.maximum.accumulate(np.flip(surface, axis), axis=axis), axis)
        votes += before & after
    return (votes >= 2) | surface


def voxel_closed_mesh(mesh: trimesh.Trimesh, config: MeshConfig = DEFAULT_MESH_CONFIG) -> trimesh.Trimesh:
    """A watertight marching-cubes surface of ``mesh``'s voxelized, filled volume (same units)."""
    filled, surface, pitch, origin = _filled_voxels(mesh, config)
    # Surface voxels straddle the true surface, so put the iso-level through them.
    field = np.where(filled & ~surface, 1.0, np.where(surface, 0.5, 0.0))
    field = np.pad(field, 1)
    verts, faces, _, _ = measure.marching_cubes(field, level=0.5 - 1e-3)
    closed = trimesh.Trimesh(vertices=(verts - 1) * pitch + origin, faces=faces[:, ::-1], process=True)
    if closed.volume < 0:
        closed.invert()
    return closed


def robust_volume(mesh: trimesh.Trimesh, config: MeshConfig = DEFAULT_MESH_CONFIG) -> tuple[float, str]:
    """Enclosed volume in the mesh's own units^3, and the method: "exact" or "voxel"."""
    if mesh.is_watertight and mesh.is_winding_consistent:
        return float(abs(mesh.volume)), "exact"
    filled, surface, pitch, _ = _filled_voxels(mesh, config)
    interior = filled & ~surface
    if not interior.any():
        return 0.0, "voxel"
    # About half of each surface voxel lies inside the true surface.
    return float((interior.sum() + 0.5 * surface.sum()) * pitch**3), "voxel"


def normalize_canonical(mesh: trimesh.Trimesh) -> tuple[trimesh.Trimesh, float, np.ndarray]:
    """Centre at the bounding-box centre and scale to a unit bounding sphere.

    Returns ``(canonical, scale, offset)`` with ``canonical = (vertices + offset) * scale``;
    a volume V in the input's units becomes ``V * scale**3`` canonical units^3 (= V_recon).
    """
    vertices = np.asarray(mesh.vertices, float)
    offset = -(vertices.min(axis=0) + vertices.max(axis=0)) / 2.0
    radius = float(np.linalg.norm(vertices + offset, axis=1).max())
    if not np.isfinite(radius) or radius <= 0:
        raise InputError("mesh has zero size; cannot normalize it")
    scale = 1.0 / radius
    canonical = mesh.copy()
    canonical.vertices = (vertices + offset) * scale
    canonical.metadata.update(mesh.metadata)
    return canonical, scale, offset


def check_mesh(
    mesh: trimesh.Trimesh, path: str | os.PathLike | None, config: MeshConfig = DEFAULT_MESH_CONFIG
) -> float:
    """Refuse a mesh with no faces, non-finite vertices or no enclosed volume; return its volume."""
    where = f" ({path})" if path is not None else ""
    if len(mesh.faces) == 0:
        raise InputError(f"mesh has no faces{where}", path=path)
    if not np.all(np.isfinite(mesh.vertices)):
        raise InputError(f"mesh has NaN or Inf vertices{where}", path=path)
    extents = np.asarray(mesh.extents, float)
    if extents.max() <= 0 or extents.min() / extents.max() < config.min_flatness:
        raise InputError(f"mesh is flat and encloses no volume{where}", path=path)
    volume, method = robust_volume(mesh, config)
    if not np.isfinite(volume) or volume <= config.min_relative_volume * float(np.prod(extents)):
        raise InputError(f"mesh encloses no volume ({method} volume {volume:.3g}){where}", path=path)
    return volume


def base_side(mesh: trimesh.Trimesh, axis: int = 2) -> int:
    """-1 if the base (table side) is at the low end of ``axis``, +1 if at the high end.

    The open cut of a scan lies on the base; without one, the base is the end with
    more surface area within 3% of the extent (food rests on a flat side).
    """
    coords = np.asarray(mesh.vertices)[:, axis]
    low, high = float(coords.min()), float(coords.max())
    loops = boundary_loops(mesh)
    if loops:
        ring = np.concatenate([np.asarray(loop) for loop in loops])
        middle = float(coords[ring].mean())
        return -1 if middle - low <= high - middle else 1
    band = 0.03 * (high - low)
    centres = np.asarray(mesh.triangles_center)[:, axis]
    area = np.asarray(mesh.area_faces)
    near_low = float(area[centres <= low + band].sum())
    near_high = float(area[centres >= high - band].sum())
    return -1 if near_low >= near_high else 1


def close_against_base(mesh_m: trimesh.Trimesh, z_up: bool | None = None) -> tuple[trimesh.Trimesh, str, bool]:
    """Turn a scan so z points up with its base at z = 0, cap its open cut on that plane and measure it.

    ``z_up`` None detects the sign (see :func:`base_side`). Each boundary loop is closed by a
    fan to its centroid dropped onto the base plane, which encloses the scan down to the table.
    Returns the closed mesh, its repair and whether it was turned over.
    """
    mesh = trimesh.Trimesh(np.asarray(mesh_m.vertices, float), np.asarray(mesh_m.faces), process=False)
    mesh.merge_vertices()
    mesh.update_faces(mesh.nondegenerate_faces())
    mesh.remove_unreferenced_vertices()
    flipped = (base_side(mesh) == 1) if z_up is None else (not z_up)
    turn = np.eye(4)
    if flipped:  # a half-turn about x keeps the mesh a proper rotation (no mirror)
        turn = trimesh.transformations.rotation_matrix(math.pi, [1, 0, 0])
        mesh.apply_transform(turn)
    lift = -float(mesh.vertices[:, 2].min())
    mesh.apply_translation([0.0, 0.0, lift])
    loops = boundary_loops(mesh)
    repair = "none"
    if loops:
        vertices, faces = [np.asarray(mesh.vertices)], [np.asarray(mesh.faces)]
        next_index = len(mesh.vertices)
        for loop in loops:
            ring = np.asarray(loop)
            apex = mesh.vertices[ring].mean(axis=0)
            apex[2] = 0.0
            vertices.append(apex[None, :])
            faces.append(np.column_stack([np.roll(ring, -1), ring, np.full(len(ring), next_index)]))
            next_index += 1
        mesh = trimesh.Trimesh(np.vstack(vertices), np.vstack(faces), process=False)
        repair = "base_closed"
    closed = clean_mesh(mesh)
    if closed.metadata[REPAIR_KEY] == "voxel_remesh":
        repair = "voxel_remesh"
    moved = trimesh.transform_points(np.asarray(mesh_m.vertices, float), turn) + [0.0, 0.0, lift]
    return carry_colours(moved, vertex_colours(mesh_m), closed), repair, bool(flipped)
