"""The encoders' torch-free side: their preprocessing in numpy, and an exported encoder run by onnxruntime.

With ``features.runtime: onnx`` the encoder is exported once (``encoders.export_onnx``, rule
``export_encoder``) and every embedding job runs the file with onnxruntime. Such a job starts
without torch (about 0.2 s to import onnxruntime against about 2 s for torch) and embeds
several times faster on one CPU thread (``benchmarks/bench_features.py``). The file carries
its encoder's name, feature version, width and preprocessing as metadata, so that a job needs
nothing else, and a file made for another encoder or version is refused.

The numpy preprocessing is the torch one's twin (``encoders.Preprocess``): resize the short side
with the antialiased bilinear or bicubic filter of ``torch.nn.functional.interpolate(...,
antialias=True)`` (the PIL filters: a triangle, or a cubic with a = -0.5, widened by the
downscale factor), centre-crop, normalize. They agree to about 2e-5 on 0..1 pixels
(``tests/test_encoder_runtime.py``).
"""

from __future__ import annotations

import json
import os
from dataclasses import asdict, dataclass
from functools import lru_cache
from pathlib import Path
from typing import Union

import numpy as np

from .errors import ConfigError, InputError
from .optional import optional_import

ImageLike = Union["PIL.Image.Image", np.ndarray]  # noqa: F821
DEFAULT_ENCODER = "efficientnet-lite0"
#: The ONNX metadata key holding the encoder's description (a JSON object).
METADATA_KEY = "realscale_encoder"


@dataclass(frozen=True)
class PreprocessConfig:
    """Resize the short side to ``resize_px``, centre-crop ``crop_px``, normalize (0..1 pixels)."""

    crop_px: int
    resize_px: int
    mean: tuple[float, float, float]
    std: tuple[float, float, float]
    interpolation: str = "bicubic"
    background_rgb: tuple[int, int, int] = (255, 255, 255)  # for images with alpha


def _kernel(interpolation: str):
    """(half width in input pixels at scale 1, filter) of an antialiased resize."""
    if interpolation == "bilinear":
        return 1.0, lambda x: np.clip(1.0 - np.abs(x), 0.0, None)
    if interpolation == "bicubic":
        a = -0.5  # the antialiased (PIL) cubic, not the -0.75 of torch's plain bicubic

        def cubic(x: np.ndarray) -> np.ndarray:
            x = np.abs(x)
            near = ((a + 2.0) * x - (a + 3.0)) * x * x + 1.0
            far = ((a * x - 5.0 * a) * x + 8.0 * a) * x - 4.0 * a
            return np.where(x < 1.0, near, np.where(x < 2.0, far, 0.0))

        return 2.0, cubic
    raise ConfigError(f"unknown interpolation {interpolation!r}: use bilinear or bicubic")


@lru_cache(maxsize=64)
def resize_weights(n_in: int, n_out: int, interpolation: str) -> np.ndarray:
    """(n_out, n_in) float64 matrix of a 1-D antialiased resize; each row sums to 1.

    Output pixel i is centred on input coordinate scale * (i + 0.5); when shrinking, the filter
    widens by the scale so that every input pixel contributes (that is the antialiasing).
    """
    half, kernel = _kernel(interpolation)
    scale = n_in / n_out
    support = half * max(scale, 1.0)
    stretch = 1.0 / max(scale, 1.0)
    weights = np.zeros((n_out, n_in))
    for i in range(n_out):
        centre = scale * (i + 0.5)
        lo = max(int(centre - support + 0.5), 0)
        hi = min(int(centre + support + 0.5), n_in)
        taps = kernel((np.arange(lo, hi) - centre + 0.5) * stretch)
        weights[i, lo:hi] = taps / taps.sum()
    return weights


def short_side_size(height: int, width: int, short_px: int) -> tuple[int, int]:
    """(height, width) with the short side at ``short_px`` and the aspect kept."""
    scale = short_px / min(height, width)
    return max(short_px, round(height * scale)), max(short_px, round(width * scale))


def resize_short_side(pixels: np.ndarray, short_px: int, interpolation: str) -> np.ndarray:
    """[3,H,W] float32 -> short side ``short_px`` (aspect kept), clamped to 0..1 as cubic filters overshoot."""
    height, width = pixels.shape[1:]
    size = short_side_size(height, width, short_px)
    if size == (height, width):
        return pixels
    rows = resize_weights(height, size[0], interpolation)
    columns = resize_weights(width, size[1], interpolation)
    resized = rows @ pixels.astype(np.float64) @ columns.T
    return np.clip(resized, 0.0, 1.0).astype(np.float32)


def to_rgb_float(image: ImageLike, background_rgb: tuple[int, int, int]) -> np.ndarray:
    """PIL image or uint8 array -> [3,H,W] float32 in 0..1, alpha composited onto the background."""
    if not isinstance(image, np.ndarray):
        if image.mode not in ("RGB", "RGBA"):
            image = image.convert("RGBA" if "A" in image.getbands() else "RGB")
        image = np.asarray(image)
    if image.dtype != np.uint8:
        raise InputError(f"expected a uint8 image, got dtype {image.dtype}")
    if image.ndim == 2:
        image = np.repeat(image[:, :, None], 3, axis=2)
    if image.ndim != 3 or image.shape[2] not in (3, 4) or min(image.shape[:2]) < 1:
        raise InputError(f"expected an HxWx3 or HxWx4 image, got shape {image.shape}")
    # C order: the resize's matrix products run ~10x slower on a transposed view
    pixels = np.ascontiguousarray(image.transpose(2, 0, 1), dtype=np.float32) / np.float32(255.0)
    if pixels.shape[0] == 4:
        alpha = pixels[3:4]
        background = np.asarray(background_rgb, dtype=np.float32).reshape(3, 1, 1) / np.float32(255.0)
        pixels = pixels[:3] * alpha + background * (1.0 - alpha)
    return pixels


def centre_crop(pixels: np.ndarray, crop_px: int) -> np.ndarray:
    height, width = pixels.shape[1:]
    top, left = (height - crop_px) // 2, (width - crop_px) // 2
    return pixels[:, top : top + crop_px, left : left + crop_px]


class ArrayPreprocess:
    """Image -> normalized float32 array [3, crop_px, crop_px] (resize short side, centre crop).

    ``encoders.Preprocess`` is the same steps with torch's resize, the reference this one matches.
    """

    def __init__(self, config: PreprocessConfig):
        self.config = config
        self._mean = np.asarray(config.mean, dtype=np.float32).reshape(3, 1, 1)
        self._std = np.asarray(config.std, dtype=np.float32).reshape(3, 1, 1)

    def _pixels(self, image: ImageLike):
        return to_rgb_float(image, self.config.background_rgb)

    def _resize(self, pixels):
        return resize_short_side(pixels, self.config.resize_px, self.config.interpolation)

    def _contiguous(self, pixels):
        return np.ascontiguousarray(pixels)

    def __call__(self, image: ImageLike):
        pixels = self._resize(self._pixels(image))  # [3,H,W], 0..1
        pixels = centre_crop(pixels, self.config.crop_px)
        return self._contiguous((pixels - self._mean) / self._std)

    def __repr__(self) -> str:
        return f"{type(self).__name__}({self.config})"


def encoder_metadata(name: str, version: str, dim: int, preprocess: PreprocessConfig) -> str:
    """The JSON that an exported file carries under METADATA_KEY."""
    return json.dumps({"encoder": name, "version": version, "dim": int(dim), "preprocess": asdict(preprocess)})


class OnnxEncoder:
    """An exported encoder run by onnxruntime: ``encoder(batch[B,3,H,W] float32) -> [B, dim] float32``."""

    def __init__(self, path: str | os.PathLike, threads: int | None = None):
        onnxruntime = optional_import("onnxruntime", "features.runtime: onnx needs the package onnxruntime (pip install onnxruntime)")

        self.path = Path(path)
        if not self.path.is_file() or self.path.stat().st_size == 0:
            raise InputError(f"exported encoder {self.path} is missing or empty", path=self.path)
        options = onnxruntime.SessionOptions()
        if threads is not None:
            options.intra_op_num_threads = max(1, int(threads))
            options.inter_op_num_threads = 1
        options.log_severity_level = 3  # errors only: the exporter's graph makes the runtime chatty
        # Idle worker threads sleep instead of spinning: the workflow runs jobs side by side on few cores.
        options.add_session_config_entry("session.intra_op.allow_spinning", "0")
        try:
            self._session = onnxruntime.InferenceSession(
                str(self.path), options, providers=["CPUExecutionProvider"]
            )
            described = self._session.get_modelmeta().custom_metadata_map.get(METADATA_KEY)
            meta = json.loads(described) if described else None
        except Exception as exc:  # onnxruntime raises its own exception types for a bad file
            raise InputError(f"cannot load exported encoder {self.path}: {exc}", path=self.path) from exc
        if not isinstance(meta, dict) or not {"encoder", "version", "dim", "preprocess"} <= set(meta):
            raise InputError(
                f"{self.path} has no {METADATA_KEY!r} metadata: export it with encoders.export_onnx",
                path=self.path,
            )
        self.name, self.version, self.dim = str(meta["encoder"]), str(meta["version"]), int(meta["dim"])
        config = dict(meta["preprocess"])
        config.update({key: tuple(config[key]) for key in ("mean", "std", "background_rgb")})
        self.preprocess = ArrayPreprocess(PreprocessConfig(**config))
        self._input = self._session.get_inputs()[0].name

    def check(self, encoder: str, version: str | None = None) -> "OnnxEncoder":
        """Refuse a file exported for another encoder, or for an older feature version."""
        if self.name != encoder or (version is not None and self.version != version):
            raise InputError(
                f"{self.path} holds {self.name} ({self.version}), not {encoder}"
                + (f" ({version})" if version is not None else "")
                + ": export it again",
                path=self.path,
            )
        return self

    def __call__(self, batch: np.ndarray) -> np.ndarray:
        batch = np.ascontiguousarray(batch, dtype=np.float32)
        if batch.ndim != 4 or batch.shape[1] != 3:
            raise ValueError(f"expected a batch [B,3,H,W], got {tuple(batch.shape)}")
        return self._session.run(None, {self._input: batch})[0].astype(np.float32, copy=False)
