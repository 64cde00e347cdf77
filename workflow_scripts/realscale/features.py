"""Frozen-encoder features of photos and render sets, written as float32 ``.npy`` files.

A photo gives a ``(dim,)`` file; a render directory gives ``(m, dim)`` rows in the order
of its ``views.json``. Models are loaded once per process (:func:`get_encoder`), and the
next batch is decoded in a background thread while the current one runs.

Two runtimes (config key ``features.runtime``): an exported ONNX file run by onnxruntime
(``Encoding.onnx``; the job never imports torch), or the torch model itself.
"""

from __future__ import annotations

import os
from concurrent.futures import ThreadPoolExecutor
from dataclasses import dataclass
from pathlib import Path
from typing import Callable, Mapping, Sequence, Union

import numpy as np

from . import versions
from .encoder_runtime import DEFAULT_ENCODER, OnnxEncoder
from .errors import InputError
from .io import load_image, load_npy, read_json, save_npy

ImageSource = Union[str, os.PathLike, np.ndarray]
VIEWS_FILE = "views.json"


@dataclass(frozen=True)
class FeatureConfig:
    """Defaults of the feature step."""

    encoder: str = DEFAULT_ENCODER
    batch_size: int = 32
    device: str = "auto"  # cuda when available, else cpu
    threads: int | None = None  # CPU threads of torch or onnxruntime; None leaves the runtime's default
    max_side_px: int = 4096  # huge photos are downsized on decode to bound memory


DEFAULTS = FeatureConfig()
_ENCODER_CACHE: dict[tuple[str, str, str], tuple] = {}
_ONNX_CACHE: dict[tuple[str, int | None], OnnxEncoder] = {}


def _encoders():
    """realscale.encoders (torch), imported by the torch runtime only: an onnx job runs without torch."""
    from . import encoders

    return encoders


def get_encoder(name: str = DEFAULTS.encoder, device: str = DEFAULTS.device, weights=None):
    """``encoders.load_encoder`` cached per (name, device, weights), so a process loads each model once."""
    encoders = _encoders()
    resolved = str(encoders.resolve_device(device))
    key = (name, resolved, "" if weights is None else str(Path(weights).expanduser().resolve()))
    if key not in _ENCODER_CACHE:
        _ENCODER_CACHE[key] = encoders.load_encoder(name, device=resolved, weights=weights)
    return _ENCODER_CACHE[key]


def get_onnx_encoder(path: str | os.PathLike, threads: int | None = None) -> OnnxEncoder:
    """An exported encoder (``encoder_runtime.OnnxEncoder``), loaded once per process."""
    key = (str(Path(path).resolve()), threads)
    if key not in _ONNX_CACHE:
        _ONNX_CACHE[key] = OnnxEncoder(path, threads=threads)
    return _ONNX_CACHE[key]


def _describe(image: ImageSource, index: int) -> str:
    return str(image) if not isinstance(image, np.ndarray) else f"array #{index}"


def _prepare(image: ImageSource, index: int, preprocess: Callable) -> np.ndarray:
    if isinstance(image, np.ndarray):
        try:
            return preprocess(image)
        except InputError as exc:
            raise InputError(f"image array #{index}: {exc.message}") from exc
    pixels = load_image(image, mode="RGBA", max_side=DEFAULTS.max_side_px)
    try:
        return preprocess(pixels)
    except InputError as exc:
        raise InputError(f"image {image}: {exc.message}", path=image) from exc


def embed_images(
    images: Sequence[ImageSource],
    model,
    preprocess: Callable,
    batch_size: int = DEFAULTS.batch_size,
    device: str = "cpu",
) -> np.ndarray:
    """Embed image files or uint8 arrays in batches -> float32 ``(n, dim)``, rows in input order.

    ``model`` is an :class:`OnnxEncoder` or a torch module (run on ``device``).
    """
    if batch_size < 1:
        raise ValueError(f"batch_size must be >= 1, got {batch_size}")
    images = list(images)
    run = model if isinstance(model, OnnxEncoder) else _encoders().torch_runner(model, device)
    starts = range(0, len(images), batch_size)

    def decode(start: int) -> np.ndarray:
        chunk = images[start : start + batch_size]
        return np.stack([np.asarray(_prepare(image, start + i, preprocess)) for i, image in enumerate(chunk)])

    rows: list[np.ndarray] = []
    # One worker decodes batch k+1 while the model runs batch k.
    with ThreadPoolExecutor(max_workers=1) as pool:
        pending = pool.submit(decode, starts[0]) if images else None
        for position, start in enumerate(starts):
            batch = pending.result()
            if position + 1 < len(starts):
                pending = pool.submit(decode, starts[position + 1])
            out = run(batch)
            bad = np.flatnonzero(~np.isfinite(out).all(axis=1))
            if bad.size:
                index = start + int(bad[0])
                where = images[index]
                raise InputError(
                    f"encoder gave NaN/Inf features for {_describe(where, index)}",
                    path=None if isinstance(where, np.ndarray) else where,
                )
            rows.append(out)
    dim = getattr(model, "dim", 0)
    return np.concatenate(rows, axis=0) if rows else np.zeros((0, dim), dtype=np.float32)


@dataclass(frozen=True)
class Encoding:
    """Which encoder embeds, and how: the options every embedding entry point shares."""

    encoder: str = DEFAULTS.encoder
    device: str = DEFAULTS.device
    weights: str | os.PathLike | None = None  # local folder or checkpoint; None: $REALSCALE_WEIGHTS_DIR or the hub
    threads: int | None = DEFAULTS.threads
    batch_size: int = DEFAULTS.batch_size
    onnx: str | os.PathLike | None = None  # the encoder exported by encoders.export_onnx; None: torch

    def embedder(self) -> Callable[[Sequence[ImageSource]], np.ndarray]:
        """A function from images to ``(n, dim)`` features; the model is loaded once, here."""
        if self.onnx is not None:
            model = get_onnx_encoder(self.onnx, self.threads).check(self.encoder, versions.feature_version(self.encoder))
            preprocess = model.preprocess
        else:
            if self.threads is not None:
                _encoders().set_threads(self.threads)
            model, preprocess, _ = get_encoder(self.encoder, device=self.device, weights=self.weights)
        return lambda images: embed_images(images, model, preprocess, batch_size=self.batch_size, device=self.device)


def embed_photos(
    photo_paths: Sequence[str | os.PathLike], out_paths: Sequence[str | os.PathLike], encoding: Encoding = Encoding()
) -> None:
    """Write one ``(dim,)`` float32 feature file per photo; the model is loaded once."""
    if len(photo_paths) != len(out_paths):
        raise ValueError(f"{len(photo_paths)} photos but {len(out_paths)} output paths")
    for row, out_path in zip(encoding.embedder()(photo_paths), out_paths):
        save_npy(out_path, row)


def embed_item(
    photo_paths: Sequence[str | os.PathLike],
    render_dirs: Mapping[str, Sequence[str | os.PathLike]],
    out_photos: str | os.PathLike,
    out_renders: Mapping[str, str | os.PathLike],
    encoding: Encoding = Encoding(),
) -> None:
    """Embed one item with one model load: its photos and the render sets of its reconstructions.

    ``out_photos`` gets ``(frames, dim)`` rows in ``photo_paths`` order. For each
    reconstructor in ``render_dirs`` (its reconstructed frames' render folders, in order),
    ``out_renders[recon]`` gets ``(frames, m, dim)``. One file per item, not per photo or
    render set: training lists every item's features as inputs, and at dataset scale the
    number of listed files is what the DAG pays for.
    """
    if set(render_dirs) != set(out_renders):
        raise ValueError(f"render sets for {sorted(render_dirs)} but outputs for {sorted(out_renders)}")
    embed = encoding.embedder()
    stacks = {}
    for recon, dirs in render_dirs.items():
        view_lists = [render_view_paths(folder) for folder in dirs]
        counts = [len(views) for views in view_lists]
        if len(set(counts)) > 1:
            odd = Path(dirs[counts.index(min(counts))]) / VIEWS_FILE
            raise InputError(f"{odd} lists {min(counts)} views, the item's other render sets {max(counts)}", path=odd)
        # One batch per render set, so the features match per-set embedding bit for bit.
        stacks[recon] = np.stack([embed(views) for views in view_lists]) if view_lists else np.zeros((0, 0, 0))
    photos = embed(photo_paths)
    # Written only once everything is embedded, so a failure leaves no output of this job.
    save_npy(out_photos, photos)
    for recon, stack in stacks.items():
        save_npy(out_renders[recon], stack)


def render_view_paths(render_dir: str | os.PathLike) -> list[Path]:
    """The PNGs named by ``render_dir/views.json`` (a list of dicts with a ``file`` key), in order."""
    render_dir = Path(render_dir)
    views_path = render_dir / VIEWS_FILE
    views = read_json(views_path)
    if not isinstance(views, list) or not views:
        raise InputError(f"{views_path} must hold a non-empty list of views", path=views_path)
    paths = []
    for index, view in enumerate(views):
        name = view.get("file") if isinstance(view, dict) else None
        if not isinstance(name, str) or not name or Path(name).is_absolute() or ".." in Path(name).parts:
            raise InputError(
                f"{views_path}: view #{index} needs a 'file' naming a PNG inside {render_dir}",
                path=views_path,
            )
        paths.append(render_dir / name)
    return paths


def embed_render_dir(
    render_dir: str | os.PathLike,
    out_npy: str | os.PathLike,
    encoding: Encoding = Encoding(),
    expected_views: int | None = None,
) -> None:
    """Write ``(m, dim)`` float32 features of a render set, rows in ``views.json`` order."""
    paths = render_view_paths(render_dir)
    if expected_views is not None and len(paths) != expected_views:
        views_path = Path(render_dir) / VIEWS_FILE
        raise InputError(
            f"{views_path} lists {len(paths)} views, expected {expected_views}", path=views_path
        )
    save_npy(out_npy, encoding.embedder()(paths))


def check_features(path: str | os.PathLike, dim: int, m: int | None = None) -> np.ndarray:
    """Load a feature file and check it: ``(dim,)`` when ``m`` is None, else ``(m, dim)``."""
    return load_npy(path, shape=(dim,) if m is None else (m, dim))
