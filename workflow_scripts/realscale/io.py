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
from PIL import Image, ImageOps, UnidentifiedImageError

from .errors import DiskFullError, InputError, is_disk_full

try:  # HEIC/HEIF, the iPhone's default format
    from pillow_heif import register_heif_opener
except ImportError:  # pragma: no cover - environment.txt installs it
    register_heif_opener = None
else:
    register_heif_opener()

#: EXIF orientations whose stored pixels are a quarter turn off the displayed frame.
QUARTER_TURNS = {5, 6, 7, 8}
EXIF_ORIENTATION = 0x0112
#: What decoding can raise for a file that is not a readable image.
DECODE_ERRORS = (UnidentifiedImageError, OSError, SyntaxError, ValueError, Image.DecompressionBombError)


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
    write_bytes(path, buffer.getbuffer())


def write_bytes(path: str | os.PathLike, data) -> None:
    """Write ``data`` (bytes or a buffer) atomically, on disk before the rename."""
    with atomic_path(path) as tmp:
        with open(tmp, "wb") as handle:
            handle.write(data)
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
    """Decode an image to a uint8 array as a viewer shows it, with an error naming the file.

    The pixels are turned by the file's EXIF orientation, so photos, boxes and masks all live in
    the displayed frame. 16-bit grey is scaled to 8 bits (16-bit colour, CMYK and greyscale
    decode through Pillow's own conversions). ``max_side`` downsizes huge
    photos on load so they cannot exhaust memory.
    """
    path = nonempty_file(path, "image")
    try:
        with Image.open(path) as image:
            if max_side is not None and max(image.size) > max_side:
                image.draft(mode, (max_side, max_side))
            image.load()
            upright = ImageOps.exif_transpose(image)
            if max_side is not None and max(upright.size) > max_side:
                upright.thumbnail((max_side, max_side))
            return np.asarray(_eight_bit(upright).convert(mode))
    except DECODE_ERRORS as exc:
        raise InputError(f"cannot decode image {path}: {exc}", path=path) from exc


def _eight_bit(image: Image.Image) -> Image.Image:
    """A 16-bit, 32-bit or float grey ``image`` as 8-bit grey (``convert`` would clip it at 255)."""
    if not (image.mode.startswith("I") or image.mode == "F"):
        return image
    values = np.nan_to_num(np.asarray(image, dtype=np.float64))
    top = values.max(initial=0.0)
    full_scale = 1.0 if image.mode == "F" and top <= 1.0 else (255.0 if top <= 255.0 else 65535.0)
    return Image.fromarray(np.clip(values / full_scale * 255.0 + 0.5, 0, 255).astype(np.uint8), mode="L")


def image_size(path: str | os.PathLike) -> tuple[int, int]:
    """(width, height) of an image as a viewer shows it (EXIF orientation), from its header."""
    try:
        with Image.open(path) as image:
            width, height = image.size
            if image.getexif().get(EXIF_ORIENTATION) in QUARTER_TURNS:
                return height, width
            return width, height
    except DECODE_ERRORS as exc:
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


#: PLY scalar types (both spellings) as numpy type codes.
_PLY_TYPES = {
    "char": "i1", "int8": "i1", "uchar": "u1", "uint8": "u1", "short": "i2", "int16": "i2",
    "ushort": "u2", "uint16": "u2", "int": "i4", "int32": "i4", "uint": "u4", "uint32": "u4",
    "float": "f4", "float32": "f4", "double": "f8", "float64": "f8",
}
_PLY_ORDER = {"binary_little_endian": "<", "binary_big_endian": ">"}


def read_triangle_ply(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray] | None:
    """(vertices (V, 3) float64, faces (F, 3) int64) of a binary triangle PLY, read with numpy;
    None for any other PLY (:func:`read_coloured_triangle_ply`)."""
    read = read_coloured_triangle_ply(path)
    return None if read is None else read[:2]


def read_coloured_triangle_ply(path: str | os.PathLike) -> tuple[np.ndarray, np.ndarray, np.ndarray | None] | None:
    """(vertices (V, 3) float64, faces (F, 3) int64, RGBA (V, 4) uint8 or None) of a binary
    triangle PLY, read with numpy; the colours are its uchar red, green, blue (and alpha) vertex
    properties, None where it has none.

    Reads the layout the workflow writes (a vertex element with x, y, z among scalar properties,
    then a face element whose only property is a list of 3 indices). Returns None for any other
    PLY (ascii, quads, more elements), which a full mesh library then reads: this one skips the
    ~1.2 s import of one in the jobs that only render meshes. A truncated file is an InputError.
    """
    path = nonempty_file(path, "mesh file")
    with open(path, "rb") as handle:
        if handle.readline().strip() != b"ply":
            return None
        order, elements = None, []
        while True:
            line = handle.readline()
            if not line:
                raise InputError(f"mesh file {path} ends inside its PLY header", path=path)
            words = line.decode("ascii", errors="replace").split()
            if not words or words[0] in ("comment", "obj_info"):
                continue
            if words[0] == "end_header":
                break
            if words[0] == "format":
                order = _PLY_ORDER.get(words[1]) if len(words) > 1 else None
            elif words[0] == "element" and len(words) == 3:
                elements.append((words[1], int(words[2]), []))
            elif words[0] == "property" and elements:
                elements[-1][2].append(words[1:])
            else:
                return None
        body = handle.read()
    if order is None or [name for name, _, _ in elements] != ["vertex", "face"]:
        return None
    (_, n_vertices, vertex_props), (_, n_faces, face_props) = elements
    if any(len(p) != 2 or p[0] not in _PLY_TYPES for p in vertex_props):
        return None
    vertex_dtype = np.dtype([(name, order + _PLY_TYPES[kind]) for kind, name in vertex_props])
    if not {"x", "y", "z"} <= set(vertex_dtype.names):
        return None
    if len(face_props) != 1 or len(face_props[0]) != 4 or face_props[0][0] != "list":
        return None
    count_kind, index_kind = face_props[0][1], face_props[0][2]
    if count_kind not in _PLY_TYPES or index_kind not in _PLY_TYPES:
        return None
    face_dtype = np.dtype([("n", order + _PLY_TYPES[count_kind]), ("v", order + _PLY_TYPES[index_kind], (3,))])
    need = n_vertices * vertex_dtype.itemsize + n_faces * face_dtype.itemsize
    if len(body) < need:
        raise InputError(f"mesh file {path} is truncated ({len(body)} of {need} bytes after its header)", path=path)
    vertex_rows = np.frombuffer(body, vertex_dtype, count=n_vertices)
    face_rows = np.frombuffer(body, face_dtype, count=n_faces, offset=n_vertices * vertex_dtype.itemsize)
    if (face_rows["n"] != 3).any():
        return None
    vertices = np.column_stack([vertex_rows[axis] for axis in "xyz"]).astype(np.float64)
    return vertices, face_rows["v"].astype(np.int64), _ply_colours(vertex_rows)


def _ply_colours(vertex_rows: np.ndarray) -> np.ndarray | None:
    """RGBA (V, 4) uint8 from a PLY's uchar colour properties (alpha 255 where it has none), or None."""
    names = vertex_rows.dtype.names
    if not {"red", "green", "blue"} <= set(names) or any(vertex_rows.dtype[c] != np.uint8 for c in ("red", "green", "blue")):
        return None
    alpha = vertex_rows["alpha"] if "alpha" in names else np.full(len(vertex_rows), 255, np.uint8)
    return np.column_stack([vertex_rows["red"], vertex_rows["green"], vertex_rows["blue"], alpha]).astype(np.uint8)
