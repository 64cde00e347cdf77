"""Glue for the per-image stages (segment, render): light imports, since these run once per item.

Like :mod:`realscale.pipeline`, each function is what one rule does, with paths
and plain config values in, so it is testable without Snakemake.
"""

from __future__ import annotations

from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np

from .errors import InputError
from .io import read_json
from .render import RenderSettings, camera_rig, render_views, subsample_views
from .segment import parse_box, segment_to_file

Log = Callable[[str], None]


# --------------------------------------------------------------------------- segment / render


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
    """
    extra = {"checkpoint": params["sam_checkpoint"]} if params.get("sam_checkpoint") else {}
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


def frame_boxes(meta_path: str | None, frame_ids: Sequence[str]) -> list[tuple[int, int, int, int] | None]:
    """Each frame's food box from an item's meta.json (None where the dataset gives none)."""
    if not meta_path:
        return [None] * len(frame_ids)
    by_frame = {f["frame_id"]: f for f in read_json(meta_path).get("frames", [])}
    return [parse_box(str(by_frame.get(frame, {}).get("food_box") or "")) for frame in frame_ids]


def box_from_file(box_path: str | None, original_size: Sequence[int], photo_size: Sequence[int]):
    """A user's food box ``<name>.box.txt`` ("x0,y0,x1,y1" in the original photo's pixels),
    in the prepared photo's pixels (which may be downscaled); None without a file."""
    if not box_path:
        return None
    try:
        box = parse_box(Path(box_path).read_text().strip())
    except (InputError, ValueError) as exc:
        raise InputError(f"box file {box_path}: {exc}", path=box_path) from None
    if box is None:
        raise InputError(f"box file {box_path} is empty; write x0,y0,x1,y1 in pixels of the photo", path=box_path)
    factor = photo_size[0] / original_size[0]
    return tuple(int(round(v * factor)) for v in box)


def render_settings(render_config: Mapping, threads: int = 1):
    """RenderSettings from the ``render`` config section."""
    return RenderSettings(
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
    from .mesh import load_mesh  # deferred: trimesh (~1.8 s), which only the render jobs need

    mesh = load_mesh(mesh_path)
    return render_views(
        np.asarray(mesh.vertices), np.asarray(mesh.faces), out_dir, render_settings(render_config, threads), log=log,
        mesh_name=str(mesh_path),
    )


def inference_view_indices(render_config: Mapping, m: int) -> np.ndarray:
    """Indices (in views.json order) of the m views averaged at inference: an even subsample of the rig."""
    rig = camera_rig(tuple(render_config["elevations_deg"]), int(render_config["views"]))
    if m > len(rig):
        raise InputError(f"predict.views = {m} but only {len(rig)} views are rendered (render.views)")
    return np.array([view.index for view in subsample_views(rig, m)], dtype=np.int64)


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
