"""Preparing a user's photo: any image format, upright, at most MAX_PHOTO_SIDE, as a PNG."""

from __future__ import annotations

from typing import Callable

from ..io import image_size, load_image, save_image

Log = Callable[[str], None]

#: Photos are worked on at most this large (pixels, longest side); larger ones are downscaled with a note.
MAX_PHOTO_SIDE = 1024


def prepare_photo(source: str, out_png: str, max_side: int = MAX_PHOTO_SIDE, log: Log = print) -> dict:
    """Decode any image, downscale huge ones, and save an RGB PNG; returns what was done."""
    pixels = load_image(source, mode="RGB", max_side=max_side)  # names the file if it is not an image
    original = image_size(source)  # as displayed: boxes beside the photo are drawn in this frame
    note = ""
    if max(original) > max_side:
        note = f"downscaled from {original[0]}x{original[1]} to {pixels.shape[1]}x{pixels.shape[0]} px"
        log(f"{source}: {note}")
    save_image(out_png, pixels)
    return {"source": str(source), "original_size": list(original), "note": note}
