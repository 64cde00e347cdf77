"""Single-view reconstruction: photo + mask -> closed mesh in the canonical frame.

A registry of backends, each ``backend(photo_path, mask, params) -> trimesh.Trimesh``
(``mask`` a bool (H, W) array). :func:`reconstruct_to_files` is the one call a rule
script makes: it runs a backend, cleans, checks and normalizes the mesh to the
canonical frame (see :mod:`realscale.mesh`: bounding-box centre at the origin,
unit bounding sphere) and writes a ``.ply`` plus a JSON sidecar whose ``V_recon``
is the volume in canonical units^3.

Backends
--------
``silhouette`` (default, no weights)
    Circular-arc inflation of the mask: a mask pixel at distance ``d`` (pixels) from
    the outline, in a blob whose inscribed radius is ``rho``, gets the half-thickness
    ``h = height_scale * sqrt(d * (2*rho - d))``. For a disk this is exactly a
    sphere; an elongated blob becomes a rounded "loaf" with circular cross-sections.
    The shape is mirrored about the image plane (``|z| <= h``), built as the zero
    level of ``h(x, y) - |z|`` by marching cubes, so it is always closed. Mesh axes:
    x = image right, y = image up, z = towards the camera. The photo is an oblique
    view, so the prior is approximate; the learned Real-Scale Module absorbs that.
    The mesh carries ``metadata["pixels_per_unit"]``: input-mask pixels per unit
    of its coordinates (its volume in pixel^3 is ``V * pixels_per_unit**3``).
    It takes the photo's colours as vertex colours: a vertex at (x, y) gets the photo pixel
    under it (the nearest mask pixel where it falls outside the mask), on the hidden side
    (z < 0) as on the visible one, since the shape is itself mirrored about the image plane.
``command``
    Runs an external single-view reconstructor. ``params["command"]`` is a template
    split like a shell line (no shell is involved unless you call one) with the
    placeholders ``{photo}`` (the original photo), ``{mask}`` (the mask as 0/255 PNG),
    ``{masked_photo}`` (RGBA crop, alpha = mask), ``{grey_photo}`` (the same crop
    composited on 50% grey, RGB), ``{masked_stem}`` (file stem of both crops),
    ``{outdir}`` (an empty folder for the result), ``{item}`` and ``{frame}``.
    The first file matching ``params["mesh_glob"]`` (default ``**/*.obj``, then
    ``**/*.ply``, ``**/*.glb``) under ``{outdir}`` is the result. Other params:
    ``timeout_s`` (seconds; the whole process group is killed past it), ``cwd``,
    ``env`` (extra environment variables), ``workdir`` (parent of the temp folder).
    Working templates:

    - TripoSR (github.com/VAST-AI-Research/TripoSR, run from its checkout via ``cwd``)::

          python run.py {photo} --output-dir {outdir}
          # or with our mask instead of its rembg step:
          python run.py {grey_photo} --no-remove-bg --output-dir {outdir}

      It writes ``{outdir}/0/mesh.obj``.
    - One-2-3-45 (github.com/One-2-3-45/One-2-3-45, ``cwd`` = its checkout; it writes
      ``exp/<image stem>/mesh.ply`` relative to the checkout, hence the copy)::

          bash -c "python run.py --img_path {masked_photo} --half_precision --output_format .ply && cp exp/{masked_stem}/mesh.ply {outdir}/mesh.ply"

``external``
    A mesh made elsewhere, read from ``{root}/{item}/{frame}.{ext}`` (params ``root``,
    ``ext``, default ``ply``).
``oracle``
    The ground-truth mesh (``params["gt_mesh"]``) put through the same cleaning and
    normalization. It is an UPPER BOUND on what any reconstructor can give, not a
    method: it leaks the true shape.

Every backend's colours (vertex or face colours, or a UV texture, which is sampled at the
vertices) are kept through cleaning and normalization and written into the ``.ply``. A
``command``, ``external`` or ``oracle`` mesh without colour stays uncoloured: its frame is the
tool's own, so no vertex is known to lie under a given photo pixel.
"""

from __future__ import annotations

import os
import shlex
import signal
import subprocess
import tempfile
from dataclasses import dataclass, fields, replace
from pathlib import Path
from typing import Any, Callable, Mapping

import cv2
import numpy as np
import trimesh
from scipy import ndimage
from skimage import measure

from . import mesh as meshlib
from .errors import ConfigError, InputError
from .io import load_image, save_image, write_json
from .segment.masks import load_mask, save_mask, validate_mask

Reconstructor = Callable[[Path, np.ndarray, dict], trimesh.Trimesh]

PIXELS_PER_UNIT_KEY = "pixels_per_unit"
#: (column, row) in photo pixels of the silhouette mesh's origin: a vertex (x, y) lies over the
#: photo's continuous pixel position (x + column, row - y).
PHOTO_ORIGIN_KEY = "photo_origin_px"
SOURCE_SCALE_KEY = "source_scale"


@dataclass(frozen=True)
class SilhouetteConfig:
    """Defaults for the ``silhouette`` backend (sizes in voxels/pixels)."""

    grid_side: int = 24  # voxels along the mask's longest side; ~5k faces for a disk
    supersample: int = 8  # distance transform is taken at grid_side * supersample pixels
    height_scale: float = 1.0  # half-thickness multiplier (1 = sphere for a disk)


@dataclass(frozen=True)
class CommandConfig:
    """Defaults for the ``command`` backend."""

    timeout_s: float = 1800.0
    mesh_glob: tuple[str, ...] = ("**/*.obj", "**/*.ply", "**/*.glb")
    crop_margin: float = 0.1  # the masked crops keep this share of the mask box around it
    stderr_tail_chars: int = 2000


DEFAULT_SILHOUETTE_CONFIG = SilhouetteConfig()
DEFAULT_COMMAND_CONFIG = CommandConfig()


def _dataclass_from(default: Any, params: dict[str, Any]) -> Any:
    names = {f.name for f in fields(default)}
    overrides = {k: v for k, v in params.items() if k in names}
    if "mesh_glob" in overrides and isinstance(overrides["mesh_glob"], str):
        overrides["mesh_glob"] = (overrides["mesh_glob"],)
    elif "mesh_glob" in overrides:
        overrides["mesh_glob"] = tuple(overrides["mesh_glob"])
    return replace(default, **overrides)


# --------------------------------------------------------------------------- silhouette


def inflate_mask(mask: np.ndarray, config: SilhouetteConfig = DEFAULT_SILHOUETTE_CONFIG) -> trimesh.Trimesh:
    """Closed mesh of the circular-arc inflation of ``mask``, in input-mask pixel units."""
    mask = np.asarray(mask, bool)
    rows, cols = np.nonzero(mask)
    if rows.size == 0:
        raise InputError("mask is empty; nothing to reconstruct")
    crop = mask[rows.min() : rows.max() + 1, cols.min() : cols.max() + 1]
    work_side = config.grid_side * config.supersample
    zoom = work_side / max(crop.shape)  # work pixels per input pixel
    work_shape = [max(1, round(n * zoom)) for n in crop.shape]
    # Resize coverage, not labels, so the outline keeps sub-pixel accuracy.
    coverage = cv2.resize(
        crop.astype(np.float32),
        (work_shape[1], work_shape[0]),
        interpolation=cv2.INTER_AREA if zoom < 1 else cv2.INTER_LINEAR,
    )
    # Pad so that the grid closes and the work size is a multiple of the supersample.
    pad = 2 * config.supersample
    padded_shape = [(-(-n // config.supersample) + 4) * config.supersample for n in work_shape]
    work = np.zeros(padded_shape, np.float32)
    work[pad : pad + work_shape[0], pad : pad + work_shape[1]] = coverage
    inside = work > 0.5
    if not inside.any():
        raise InputError("mask is too small to reconstruct")

    # Signed distance to the outline (work pixels), the outline half a pixel out.
    distance_out, nearest = ndimage.distance_transform_edt(~inside, return_indices=True)
    signed = np.where(inside, ndimage.distance_transform_edt(inside) - 0.5, 0.5 - distance_out)
    labels, count = ndimage.label(inside, structure=np.ones((3, 3), bool))
    rho = np.asarray(ndimage.maximum(signed, labels, index=np.arange(1, count + 1)))
    nearest_label = labels[nearest[0], nearest[1]]  # outside pixels take their nearest blob's radius
    blob_rho = rho[np.maximum(nearest_label, 1) - 1]
    # Work with h^2 - z^2: smooth across the outline (h itself has a sqrt cusp there),
    # so marching cubes interpolates the rim without bias. Outside, h^2 continues
    # linearly with its slope at the outline, 2*rho.
    depth = np.clip(signed, 0.0, None)
    squared = np.where(inside, depth * np.clip(2 * blob_rho - depth, 0.0, None), 2 * blob_rho * signed)
    height_sq = config.height_scale**2 * squared

    step = config.supersample
    coarse = height_sq.reshape(height_sq.shape[0] // step, step, height_sq.shape[1] // step, step).mean(axis=(1, 3))
    z_cells = int(np.ceil(np.sqrt(max(coarse.max(), 0.0)) / step)) + 2
    z = np.arange(-z_cells, z_cells + 1) * step
    field = coarse[:, :, None] - (z**2)[None, None, :]
    field = np.pad(field, 1, constant_values=-float(step) ** 2)
    verts, faces, _, _ = measure.marching_cubes(field, level=0.0, spacing=(step, step, step))
    # Voxel (row, col, z) -> x right, y up, z towards camera; work pixels -> input pixels.
    # The absolute position does not matter: the mesh is recentred when normalized.
    positions = np.column_stack([verts[:, 1], -verts[:, 0], verts[:, 2]]) / zoom
    result = trimesh.Trimesh(vertices=positions, faces=faces, process=True)
    if result.volume < 0:
        result.invert()
    # Field sample j sits at the centre of work pixel block j - 1 (np.pad added one), which is
    # pad work pixels into the crop: back to continuous input-photo pixels.
    shift = (step / 2 + pad) / zoom
    result.metadata[PHOTO_ORIGIN_KEY] = (float(cols.min() - shift), float(rows.min() - shift))
    return result


def photo_vertex_colours(photo: np.ndarray, mask: np.ndarray, vertices: np.ndarray, origin: tuple[float, float]) -> np.ndarray:
    """(V, 4) uint8 RGBA: the photo's colour under each vertex of a silhouette mesh, both sides alike.

    ``origin`` is the mesh's :data:`PHOTO_ORIGIN_KEY`. A vertex over a pixel outside the mask (the
    rim lies up to half a voxel out) takes the nearest mask pixel, so no plate or table colour
    leaks onto the food.
    """
    vertices = np.asarray(vertices, float)
    height, width = mask.shape
    cols = np.clip(np.floor(vertices[:, 0] + origin[0]).astype(int), 0, width - 1)
    rows = np.clip(np.floor(origin[1] - vertices[:, 1]).astype(int), 0, height - 1)
    _, (near_rows, near_cols) = ndimage.distance_transform_edt(~mask, return_indices=True)
    rgb = photo[near_rows[rows, cols], near_cols[rows, cols], :3]
    return np.column_stack([rgb, np.full(len(rgb), 255)]).astype(np.uint8)


def _reconstruct_silhouette(photo_path: Path, mask: np.ndarray, params: dict) -> trimesh.Trimesh:
    config = _dataclass_from(DEFAULT_SILHOUETTE_CONFIG, params)
    inflated = inflate_mask(mask, config)
    inflated.metadata[PIXELS_PER_UNIT_KEY] = 1.0  # built in input-mask pixels
    photo = _photo_like(photo_path, mask)
    colours = photo_vertex_colours(photo, mask, inflated.vertices, inflated.metadata[PHOTO_ORIGIN_KEY])
    inflated.visual = trimesh.visual.ColorVisuals(inflated, vertex_colors=colours)
    return inflated


def _photo_like(photo_path: Path, mask: np.ndarray) -> np.ndarray:
    """The RGB photo of ``mask``, refused where its size is not the mask's."""
    photo = load_image(photo_path, mode="RGB")
    if photo.shape[:2] != mask.shape:
        raise InputError(
            f"photo {photo_path} is {photo.shape[1]}x{photo.shape[0]} px but its mask is "
            f"{mask.shape[1]}x{mask.shape[0]} px",
            path=photo_path,
        )
    return photo


# --------------------------------------------------------------------------- command


def _write_masked_crops(
    photo_path: Path, mask: np.ndarray, folder: Path, stem: str, margin: float
) -> tuple[Path, Path]:
    """RGBA crop (alpha = mask) and the same crop on 50% grey, square around the mask."""
    photo = _photo_like(photo_path, mask)
    rows, cols = np.nonzero(mask)
    centre_r, centre_c = (rows.min() + rows.max()) / 2, (cols.min() + cols.max()) / 2
    half = (1 + 2 * margin) * max(rows.max() - rows.min() + 1, cols.max() - cols.min() + 1) / 2
    r0, c0 = int(np.floor(centre_r - half)), int(np.floor(centre_c - half))
    side = int(np.ceil(2 * half))
    rgba = np.zeros((side, side, 4), np.uint8)
    src_r0, src_c0 = max(r0, 0), max(c0, 0)
    src_r1, src_c1 = min(r0 + side, mask.shape[0]), min(c0 + side, mask.shape[1])
    dst = (slice(src_r0 - r0, src_r1 - r0), slice(src_c0 - c0, src_c1 - c0))
    rgba[dst + (slice(0, 3),)] = photo[src_r0:src_r1, src_c0:src_c1]
    rgba[dst + (3,)] = np.where(mask[src_r0:src_r1, src_c0:src_c1], 255, 0)
    alpha = rgba[..., 3:4].astype(np.float32) / 255
    grey = (rgba[..., :3] * alpha + 127.5 * (1 - alpha)).round().astype(np.uint8)
    masked_path, grey_path = folder / f"{stem}.png", folder / f"{stem}_grey.png"
    save_image(masked_path, rgba)
    save_image(grey_path, grey)
    return masked_path, grey_path


def _stderr_tail(path: Path, limit: int) -> str:
    text = path.read_text(errors="replace") if path.is_file() else ""
    return text[-limit:].strip() or "(no stderr)"


def _reconstruct_command(photo_path: Path, mask: np.ndarray, params: dict) -> trimesh.Trimesh:
    template = params.get("command")
    if not template:
        raise ConfigError(
            "reconstructor 'command' needs params.command, e.g. 'python run.py {photo} --output-dir {outdir}'"
        )
    config = _dataclass_from(DEFAULT_COMMAND_CONFIG, params)
    item, frame = str(params.get("item", "item")), str(params.get("frame", "frame"))
    workdir = params.get("workdir")
    if workdir is not None:
        Path(workdir).mkdir(parents=True, exist_ok=True)
    with tempfile.TemporaryDirectory(prefix=f"recon_{item}_{frame}_", dir=workdir) as tmp:
        tmp_dir = Path(tmp).resolve()  # absolute: the tool may run in another cwd
        values = _command_inputs(photo_path, mask, tmp_dir, item, frame, config.crop_margin)
        outdir = Path(values["outdir"])
        try:
            argv = [token.format(**values) for token in shlex.split(template)]
        except (KeyError, IndexError, ValueError) as exc:
            raise ConfigError(f"bad reconstructor command template {template!r}: {exc}") from exc
        stderr_path = tmp_dir / "stderr.txt"
        code = _run_reconstructor(argv, photo_path, params, config, tmp_dir / "stdout.txt", stderr_path)
        if code != 0:
            raise InputError(
                f"reconstructor exited with code {code} on photo {photo_path}; stderr tail:\n"
                f"{_stderr_tail(stderr_path, config.stderr_tail_chars)}",
                path=photo_path,
            )
        found = next((p for pattern in config.mesh_glob for p in sorted(outdir.glob(pattern)) if p.is_file()), None)
        if found is None:
            raise InputError(
                f"reconstructor wrote no mesh matching {list(config.mesh_glob)} for photo {photo_path}; "
                f"stderr tail:\n{_stderr_tail(stderr_path, config.stderr_tail_chars)}",
                path=photo_path,
            )
        return meshlib.load_mesh(found)


def _command_inputs(
    photo_path: Path, mask: np.ndarray, tmp_dir: Path, item: str, frame: str, margin: float
) -> dict[str, str]:
    """Write the mask and the masked crops into ``tmp_dir``; the values of the template's placeholders."""
    outdir = tmp_dir / "out"
    outdir.mkdir()
    mask_path = tmp_dir / "mask.png"
    save_mask(mask, mask_path)
    stem = f"{item}__{frame}"
    masked, grey = _write_masked_crops(photo_path, mask, tmp_dir, stem, margin)
    return {
        "photo": str(Path(photo_path).resolve()),
        "mask": str(mask_path),
        "masked_photo": str(masked),
        "grey_photo": str(grey),
        "masked_stem": stem,
        "outdir": str(outdir),
        "item": item,
        "frame": frame,
    }


def _run_reconstructor(
    argv: list[str], photo_path: Path, params: dict, config: CommandConfig, stdout_path: Path, stderr_path: Path
) -> int:
    """Run ``argv`` in its own process group, output to the two files; its exit code.

    Past ``config.timeout_s``, or when interrupted, the whole group is killed.
    """
    env = dict(os.environ, **{k: str(v) for k, v in (params.get("env") or {}).items()})
    with open(stdout_path, "wb") as out, open(stderr_path, "wb") as err:
        try:
            process = subprocess.Popen(
                argv, stdout=out, stderr=err, cwd=params.get("cwd"), env=env, start_new_session=True
            )
        except OSError as exc:
            raise InputError(
                f"cannot start reconstructor {argv[0]!r} for photo {photo_path}: {exc}", path=photo_path
            ) from exc
        try:
            return process.wait(timeout=config.timeout_s)
        except subprocess.TimeoutExpired:
            _kill_group(process)
            raise InputError(
                f"reconstructor timed out after {config.timeout_s:g} s on photo {photo_path} "
                f"(process group killed); stderr tail:\n{_stderr_tail(stderr_path, config.stderr_tail_chars)}",
                path=photo_path,
                item=params.get("item"),
                frame=params.get("frame"),
            )
        finally:
            if process.poll() is None:  # interrupted (e.g. KeyboardInterrupt): never leave it running
                _kill_group(process)


def _kill_group(process: subprocess.Popen) -> None:
    try:
        os.killpg(process.pid, signal.SIGKILL)
    except ProcessLookupError:
        pass
    process.wait()


# --------------------------------------------------------------------------- external / oracle


def _reconstruct_external(photo_path: Path, mask: np.ndarray, params: dict) -> trimesh.Trimesh:
    root = params.get("root")
    if not root:
        raise ConfigError("reconstructor 'external' needs params.root (folder laid out as {item}/{frame}.{ext})")
    ext = str(params.get("ext", "ply")).lstrip(".")
    return meshlib.load_mesh(Path(root) / str(params.get("item")) / f"{params.get('frame')}.{ext}")


def _reconstruct_oracle(photo_path: Path, mask: np.ndarray, params: dict) -> trimesh.Trimesh:
    gt_mesh = params.get("gt_mesh")
    if not gt_mesh:
        raise ConfigError("reconstructor 'oracle' needs params.gt_mesh (the ground-truth mesh path)")
    return meshlib.load_mesh(gt_mesh)


_RECONSTRUCTORS: dict[str, Reconstructor] = {
    "silhouette": _reconstruct_silhouette,
    "command": _reconstruct_command,
    "external": _reconstruct_external,
    "oracle": _reconstruct_oracle,
}

# Backends that never look at the mask (it may be None for them).
MASK_FREE_BACKENDS = frozenset({"external", "oracle"})


def available_reconstructors() -> list[str]:
    """Names accepted by :func:`reconstruct` and :func:`reconstruct_to_files`."""
    return sorted(_RECONSTRUCTORS)


def get_reconstructor(name: str) -> Reconstructor:
    """The backend function registered as ``name``."""
    if name not in _RECONSTRUCTORS:
        raise ConfigError(f"unknown reconstructor {name!r}; available: {available_reconstructors()}")
    return _RECONSTRUCTORS[name]


def reconstruct(
    backend: str,
    photo_path: str | os.PathLike,
    mask: np.ndarray | None,
    params: dict[str, Any] | None = None,
    source: str | os.PathLike | None = None,
) -> tuple[trimesh.Trimesh, dict[str, Any]]:
    """Run ``backend``, then clean, check and normalize its mesh to the canonical frame.

    Returns ``(canonical_mesh, info)`` with info keys V_recon (canonical units^3),
    volume_method, watertight, repair, pixels_per_unit (None where unknown),
    n_faces and source_scale (canonical units per backend unit).
    """
    function = get_reconstructor(backend)
    raw = function(Path(photo_path), mask, dict(params or {}))
    raw_ppu = raw.metadata.get(PIXELS_PER_UNIT_KEY)
    where = source if source is not None else photo_path
    meshlib.check_mesh(raw, where)  # before repair, which could give a sheet some thickness
    cleaned = meshlib.clean_mesh(raw)
    meshlib.check_mesh(cleaned, where)
    canonical, scale, _ = meshlib.normalize_canonical(cleaned)
    volume, method = meshlib.robust_volume(canonical)
    repair = cleaned.metadata.get(meshlib.REPAIR_KEY, meshlib.REPAIR_NONE)
    if repair == meshlib.REPAIR_VOXEL:
        method = "voxel"  # exact volume of a voxel surrogate: say so
    info = {
        "V_recon": volume,
        "volume_method": method,
        "watertight": bool(canonical.is_watertight),
        "repair": repair,
        "pixels_per_unit": None if raw_ppu is None else float(raw_ppu) / scale,
        "n_faces": int(len(canonical.faces)),
        "source_scale": float(scale),
    }
    return canonical, info


def reconstruct_to_files(
    backend: str,
    photo_path: str | os.PathLike,
    mask_path: str | os.PathLike | None,
    out_mesh: str | os.PathLike,
    out_sidecar: str | os.PathLike,
    params: dict[str, Any] | None,
    item: str,
    frame: str,
) -> dict[str, Any]:
    """Reconstruct one item/frame and write the canonical ``.ply`` and its JSON sidecar.

    The sidecar (also returned) holds item_id, frame_id, backend, V_recon (canonical
    units^3), volume_method ("exact"/"voxel"), watertight, repair, pixels_per_unit
    (input-mask pixels per canonical unit, null where unknown), n_faces and
    source_scale. Any InputError is re-raised tagged with item and frame.
    """
    params = dict(params or {}, item=item, frame=frame)
    try:
        if mask_path is None:
            if backend not in MASK_FREE_BACKENDS:
                raise ConfigError(f"reconstructor {backend!r} needs a mask file")
            mask = None
        else:
            mask = validate_mask(load_mask(mask_path), mask_path)
        source = {"oracle": params.get("gt_mesh"), "silhouette": mask_path}.get(backend, photo_path)
        canonical, info = reconstruct(backend, photo_path, mask, params, source=source)
    except InputError as exc:
        raise exc.for_item(item, frame) from exc
    sidecar = {"item_id": item, "frame_id": frame, "backend": backend, **info}
    meshlib.save_mesh(canonical, out_mesh)
    write_json(out_sidecar, sidecar)
    return sidecar


def reconstruct_params(recon_config: Mapping, gt_mesh: str | None = None) -> dict:
    """Backend params for :func:`realscale.reconstruct.reconstruct_to_files` from the ``reconstruct`` config section."""
    params = {
        "command": recon_config.get("command", ""),
        "mesh_glob": recon_config.get("mesh_glob", "**/*.obj"),
        "timeout_s": recon_config.get("timeout_s", 900),
        "cwd": recon_config.get("command_cwd") or None,
        "root": recon_config.get("external_root", ""),
        "ext": recon_config.get("external_ext", "ply"),
    }
    if gt_mesh:
        params["gt_mesh"] = gt_mesh
    return params
