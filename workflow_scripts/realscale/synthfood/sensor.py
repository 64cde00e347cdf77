"""What a phone camera does to a clean render: exposure, white balance, blur, noise and JPEG.

The renders are noiseless, perfectly exposed and lossless; phone photos are none of those.
Each effect is drawn per frame (:func:`sample_sensor`) and applied to the 8-bit RGB render
(:func:`apply_sensor`), so a frame re-renders to the same photo. The masks are untouched: the
effects change the pixels' values, not where the food is.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import cv2
import numpy as np
from scipy import ndimage


@dataclass(frozen=True)
class SensorRanges:
    """Ranges the per-frame effects are drawn from (uniform; exposure is log-uniform)."""

    exposure: tuple[float, float] = (0.75, 1.3)  # gain on the linear image
    white_balance: float = 0.08  # each of R and B gains within 1 +- this, G fixed
    blur_sigma_px: tuple[float, float] = (0.0, 0.8)  # defocus / hand shake, Gaussian sigma
    noise_sigma: tuple[float, float] = (0.0, 4.0)  # sensor noise, in 8-bit levels
    jpeg_quality: tuple[int, int] = (60, 95)


@dataclass(frozen=True)
class SensorEffects:
    """The effects of one frame (identity: gain 1, gains 1, no blur, no noise, no JPEG)."""

    exposure: float = 1.0
    gain_r: float = 1.0
    gain_b: float = 1.0
    blur_sigma_px: float = 0.0
    noise_sigma: float = 0.0
    jpeg_quality: int = 0  # 0 = no compression
    seed: int = 0


def sample_sensor(rng: np.random.Generator, ranges: SensorRanges = SensorRanges()) -> SensorEffects:
    """One frame's effects drawn from ``ranges``."""
    low, high = ranges.exposure
    return SensorEffects(
        exposure=float(math.exp(rng.uniform(math.log(low), math.log(high)))),
        gain_r=float(1.0 + rng.uniform(-ranges.white_balance, ranges.white_balance)),
        gain_b=float(1.0 + rng.uniform(-ranges.white_balance, ranges.white_balance)),
        blur_sigma_px=float(rng.uniform(*ranges.blur_sigma_px)),
        noise_sigma=float(rng.uniform(*ranges.noise_sigma)),
        jpeg_quality=int(rng.integers(ranges.jpeg_quality[0], ranges.jpeg_quality[1] + 1)),
        seed=int(rng.integers(0, 2**31 - 1)),
    )


def _to_linear(srgb: np.ndarray) -> np.ndarray:
    return np.where(srgb <= 0.04045, srgb / 12.92, ((srgb + 0.055) / 1.055) ** 2.4)


def _to_srgb(linear: np.ndarray) -> np.ndarray:
    linear = np.clip(linear, 0.0, 1.0)
    return np.where(linear <= 0.0031308, linear * 12.92, 1.055 * linear ** (1 / 2.4) - 0.055)


def apply_sensor(rgb: np.ndarray, effects: SensorEffects) -> np.ndarray:
    """``rgb`` (H, W, 3) uint8 as the camera of ``effects`` would have recorded it (uint8)."""
    if rgb.ndim != 3 or rgb.shape[2] != 3 or rgb.dtype != np.uint8:
        raise ValueError(f"expected an (H, W, 3) uint8 image, got {rgb.shape} {rgb.dtype}")
    # Exposure and white balance act on light, so on linear values; highlights clip as on a sensor.
    linear = _to_linear(rgb.astype(np.float32) / 255.0)
    linear = linear * (effects.exposure * np.array([effects.gain_r, 1.0, effects.gain_b], dtype=np.float32))
    image = _to_srgb(linear) * 255.0
    if effects.blur_sigma_px > 0:
        image = ndimage.gaussian_filter(image, sigma=(effects.blur_sigma_px, effects.blur_sigma_px, 0.0))
    if effects.noise_sigma > 0:
        noise = np.random.default_rng(effects.seed).normal(0.0, effects.noise_sigma, size=image.shape)
        image = image + noise.astype(np.float32)
    out = np.clip(np.rint(image), 0, 255).astype(np.uint8)
    if effects.jpeg_quality > 0:
        # In memory (no file is written): OpenCV's codec wants BGR.
        ok, encoded = cv2.imencode(".jpg", cv2.cvtColor(out, cv2.COLOR_RGB2BGR), [cv2.IMWRITE_JPEG_QUALITY, int(effects.jpeg_quality)])
        if not ok:
            raise RuntimeError("JPEG encoding of a photo failed")
        out = cv2.cvtColor(cv2.imdecode(encoded, cv2.IMREAD_COLOR), cv2.COLOR_BGR2RGB)
    return out
