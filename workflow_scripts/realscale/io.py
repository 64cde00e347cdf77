"""Atomic writers and checked readers shared by every stage.

Every writer goes through :func:`atomic_path`: the data lands in a temp file in
the destination's own directory and is renamed into place only once complete, so
a killed job never leaves a file that looks finished.
"""

from __future__ import annotations

import contextlib
from io import BytesIO
import json
import os
import tempfile
from pathlib import Path
from typing import Any, Iterator

import numpy as np
from PIL import Image, UnidentifiedImageError

from .errors import DiskFullError, InputError, is_disk_full


@contextlib.contextmanager
def atomic_path(path: str | os.PathLike, suffix: str | None = None) -> Iterator[Path]:
    """Yield a temp path beside ``path``; rename it onto ``path`` on success.

    The temp name keeps the destination's extension (or ``suffix``) so that
    writers which pick a format from the extension (PIL, trimesh) still work.
    On any exception the temp file is removed and ``path`` is left untouched; a full
    disk is reported as :class:`DiskFullError` naming ``path``.
    """
    path = Path(path)
    path.parent.mkdir(parents=True, exist_ok=True)
    ext = suffix if suffix is not None else "".join(path.suffixes[-1:])
    fd, tmp_name = tempfile.mkstemp(prefix=f".{path.stem}.", suffix=f".tmp{ext}", dir=path.parent)
    os.close(fd)
    tmp = Path(tmp_name)
    try:
        yield tmp
        os.replace(tmp, path)
    except BaseException as exc:
        tmp.unlink(missing_ok=True)
        if is_disk_full(exc) and not isinstance(exc, DiskFullError):
            raise DiskFullError(path) from exc
        raise


def write_text(path: str | os.PathLike, text: str) -> None:
    with atomic_path(path) as tmp:
        tmp.write_text(text)


def write_json(path: str | os.PathLike, obj: Any) -> None:
    write_text(path, json.dumps(obj, indent=2, sort_keys=True, default=_json_default) + "\n")


def _json_default(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, np.ndarray):
        return value.tolist()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"not JSON serialisable: {type(value).__name__}")


def read_json(path: str | os.PathLike, what: str = "file") -> Any:
    """Parse a JSON file; ``what`` names it in the error when it is missing."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"missing {what} {path}", path=path)
    try:
        return json.loads(path.read_text())
    except json.JSONDecodeError as exc:
        raise InputError(f"invalid JSON in {path}: {exc}", path=path) from exc


def save_npy(path: str | os.PathLike, array: np.ndarray) -> None:
    """Save a float32 array atomically; refuse NaN/Inf so no poisoned cache is written."""
    array = np.asarray(array, dtype=np.float32)
    if not np.all(np.isfinite(array)):
        raise InputError(f"refusing to write non-finite values to {path}", path=path)
    # Serialised in memory first: numpy's own short-write error carries no errno, so a
    # full disk would not be recognised as one.
    buffer = BytesIO()
    np.save(buffer, array)
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as handle:
            handle.write(buffer.getbuffer())
            handle.flush()
            os.fsync(handle.fileno())


def load_npy(path: str | os.PathLike, shape: tuple[int | None, ...] | None = None) -> np.ndarray:
    """Load a float32 array and check its shape (``None`` matches any size) and finiteness."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"missing feature file {path}", path=path)
    try:
        array = np.load(path, allow_pickle=False)
    except (ValueError, OSError, EOFError) as exc:
        raise InputError(f"unreadable array file {path}: {exc}", path=path) from exc
    if shape is not None:
        ok = array.ndim == len(shape) and all(
            want is None or want == got for want, got in zip(shape, array.shape)
        )
        if not ok:
            want_text = "(" + ", ".join("*" if s is None else str(s) for s in shape) + ")"
            raise InputError(
                f"array in {path} has shape {array.shape}, expected {want_text}", path=path
            )
    if not np.all(np.isfinite(array)):
        raise InputError(f"array in {path} holds NaN or Inf", path=path)
    return array.astype(np.float32, copy=False)


def nonempty_file(path: str | os.PathLike, what: str) -> Path:
    """``path`` as a Path, refused (naming it as ``what``) when it is missing or 0 bytes long."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"missing {what} {path}", path=path)
    if path.stat().st_size == 0:
        raise InputError(f"{what} {path} is empty (0 bytes)", path=path)
    return path


def load_image(path: str | os.PathLike, mode: str = "RGB", max_side: int | None = None) -> np.ndarray:
    """Decode an image to a uint8 array, with an error naming the file if it is not one.

    ``max_side`` downsizes huge photos on load so they cannot exhaust memory.
    """
    path = nonempty_file(path, "image")
    try:
        with Image.open(path) as image:
            if max_side is not None and max(image.size) > max_side:
                image.draft(mode, (max_side, max_side))
                image.thumbnail((max_side, max_side))
            image.load()
            return np.asarray(image.convert(mode))
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        raise InputError(f"cannot decode image {path}: {exc}", path=path) from exc


def image_size(path: str | os.PathLike) -> tuple[int, int]:
    """(width, height) of an image from its header, with an error naming the file."""
    try:
        with Image.open(path) as image:
            return image.size
    except (UnidentifiedImageError, OSError, SyntaxError, ValueError) as exc:
        raise InputError(f"cannot decode image {path}: {exc}", path=path) from exc


def save_image(path: str | os.PathLike, array: np.ndarray) -> None:
    """Write a uint8 (H, W[, C]) array as PNG atomically."""
    with atomic_path(path) as tmp:
        Image.fromarray(np.asarray(array)).save(tmp, format="PNG")


def write_csv(path: str | os.PathLike, frame) -> None:
    """Write a pandas DataFrame atomically, without its index."""
    with atomic_path(path) as tmp:
        frame.to_csv(tmp, index=False)


def cell_text(value) -> str:
    """A table cell as text: None and NaN are empty, the rest is stripped."""
    return "" if value is None or (isinstance(value, float) and value != value) else str(value).strip()


def number_or_nan(value) -> float:
    """A table or params value as a float; None and empty (how params carry NaN) are NaN."""
    if value is None or (isinstance(value, str) and not value.strip()):
        return float("nan")
    return float(value)
