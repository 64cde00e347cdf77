"""The real-scale mesh: a canonical reconstruction scaled by cbrt(v_hat) into metres, so that its
volume is the estimate's (rule real_scale_meshes, and each estimate's .glb)."""

from __future__ import annotations

import os
from pathlib import Path
from typing import Callable, Sequence

import numpy as np
import pandas as pd
import trimesh

from .errors import InputError
from .io import atomic_path
from .units import ML_PER_CUBIC_METRE


def scale_to_metres(canonical_mesh, v_hat: float):
    """The reconstruction scaled to metres: volume [m^3] * 1e6 = v_hat * V_recon [mL].

    ``v_hat`` is in mL per canonical-unit^3, so the linear factor is cbrt(v_hat * 1e-6).
    Returns a new trimesh.Trimesh; the input is not modified.
    """
    if not (np.isfinite(v_hat) and v_hat > 0):
        raise InputError(f"scale factor v_hat must be finite and > 0, got {v_hat}")
    mesh = canonical_mesh.copy()
    mesh.apply_scale(float(np.cbrt(float(v_hat) / ML_PER_CUBIC_METRE)))
    return mesh


def write_real_scale_mesh(
    canonical_path: str | os.PathLike, v_hat: float, out_path: str | os.PathLike
) -> float:
    """Load a canonical mesh, scale it to metres (:func:`scale_to_metres`), write it atomically.

    The output format follows ``out_path``'s extension. Returns the scaled volume in mL.
    """
    canonical_path = Path(canonical_path)
    if not canonical_path.is_file():
        raise InputError(f"missing mesh {canonical_path}", path=canonical_path)
    try:
        mesh = trimesh.load(canonical_path, force="mesh", process=False)
    except Exception as exc:  # trimesh raises many types for a bad file
        raise InputError(f"cannot read mesh {canonical_path}: {exc}", path=canonical_path) from exc
    if not isinstance(mesh, trimesh.Trimesh) or len(mesh.faces) == 0:
        raise InputError(f"mesh {canonical_path} has no faces", path=canonical_path)
    scaled = scale_to_metres(mesh, v_hat)
    out_path = Path(out_path)
    with atomic_path(out_path) as tmp:
        scaled.export(tmp, file_type=out_path.suffix.lstrip(".").lower())
    return float(abs(scaled.volume) * ML_PER_CUBIC_METRE)


def write_real_scale_meshes(predictions_csv: str, mesh_paths: Sequence[str], out_paths: Sequence[str], log: Callable[[str], None] = print):
    """Scale each test item's headline reconstruction by cbrt(v_hat) into metres; check V_est is kept."""
    predictions = pd.read_csv(predictions_csv, dtype={"item_id": str, "frame_id": str})
    headline = predictions[predictions.headline.astype(bool)].set_index("item_id")
    for mesh_path, out_path in zip(mesh_paths, out_paths):
        item = Path(out_path).stem
        if item not in headline.index:
            raise InputError(f"no headline prediction for this item in {predictions_csv}", item=item, path=predictions_csv)
        row = headline.loc[item]
        volume_ml = write_real_scale_mesh(mesh_path, float(row.v_hat), out_path)
        if abs(volume_ml - row.V_est_ml) > 0.005 * row.V_est_ml:
            raise InputError(f"scaled mesh holds {volume_ml:.2f} mL but V_est is {row.V_est_ml:.2f} mL", path=out_path, item=item)
        log(f"{item}: {volume_ml:.1f} mL real-scale mesh -> {out_path}")
