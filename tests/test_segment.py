"""Segmenters, mask validation and mask files."""

from __future__ import annotations

import numpy as np
import pytest
from PIL import Image

from realscale import segment as seg
from realscale.errors import ConfigError, InputError

HEIGHT, WIDTH = 200, 260


def _disk(centre=(110, 140), radius=60) -> np.ndarray:
    rows, cols = np.mgrid[:HEIGHT, :WIDTH]
    return (rows - centre[0]) ** 2 + (cols - centre[1]) ** 2 < radius**2


def _textured_photo(disk: np.ndarray, seed: int = 0) -> np.ndarray:
    rng = np.random.default_rng(seed)
    photo = rng.integers(0, 70, (HEIGHT, WIDTH, 3)).astype(np.uint8)
    photo[::9] += 40  # stripes, so the background is not flat
    photo[disk] = np.clip(rng.normal(205, 15, (int(disk.sum()), 3)), 0, 255).astype(np.uint8)
    return photo


def _iou(a: np.ndarray, b: np.ndarray) -> float:
    return float((a & b).sum() / (a | b).sum())


def test_registry_lists_the_segmenters():
    assert {"provided", "alpha", "grabcut", "sam"} <= set(seg.available_segmenters())
    with pytest.raises(ConfigError, match="unknown segmenter"):
        seg.segment("nope", "photo.png")


def test_grabcut_finds_a_bright_disk_on_dark_texture(tmp_path):
    disk = _disk()
    Image.fromarray(_textured_photo(disk)).save(tmp_path / "photo.png")
    mask = seg.segment("grabcut", tmp_path / "photo.png")
    assert mask.shape == disk.shape and mask.dtype == bool
    assert _iou(mask, disk) > 0.8
    again = seg.segment("grabcut", tmp_path / "photo.png")
    assert np.array_equal(mask, again)  # deterministic


def test_grabcut_on_off_centre_disk_at_reduced_resolution(tmp_path):
    disk = _disk(centre=(70, 80), radius=40)
    Image.fromarray(_textured_photo(disk, seed=1)).save(tmp_path / "photo.png")
    mask = seg.segment("grabcut", tmp_path / "photo.png", params={"max_side": 128})
    assert mask.shape == disk.shape
    assert _iou(mask, disk) > 0.8


def test_provided_mask_grey_or_rgb(tmp_path):
    disk = _disk()
    Image.fromarray(_textured_photo(disk)).save(tmp_path / "photo.png")
    rgb = np.zeros((HEIGHT, WIDTH, 3), np.uint8)
    rgb[disk] = (0, 0, 3)  # dim blue still counts as foreground
    Image.fromarray(rgb).save(tmp_path / "mask_rgb.png")
    assert np.array_equal(
        seg.segment("provided", tmp_path / "photo.png", provided_mask=tmp_path / "mask_rgb.png"), disk
    )


def test_provided_falls_back_to_alpha(tmp_path):
    disk = _disk()
    rgba = np.dstack([_textured_photo(disk), np.where(disk, 255, 0).astype(np.uint8)])
    Image.fromarray(rgba).save(tmp_path / "photo.png")
    assert np.array_equal(seg.segment("provided", tmp_path / "photo.png"), disk)
    assert np.array_equal(seg.segment("alpha", tmp_path / "photo.png"), disk)


def test_photo_without_alpha_and_without_mask_is_refused(tmp_path):
    Image.fromarray(_textured_photo(_disk())).save(tmp_path / "opaque.png")
    with pytest.raises(InputError, match="opaque.png.*no alpha"):
        seg.segment("provided", tmp_path / "opaque.png")


def test_mask_of_other_size_is_refused(tmp_path):
    Image.fromarray(_textured_photo(_disk())).save(tmp_path / "photo.png")
    Image.fromarray(np.full((10, 10), 255, np.uint8)).save(tmp_path / "small_mask.png")
    with pytest.raises(InputError, match="small_mask.png"):
        seg.segment("provided", tmp_path / "photo.png", provided_mask=tmp_path / "small_mask.png")


def test_undecodable_photo_names_the_file(tmp_path):
    (tmp_path / "broken.jpg").write_bytes(b"\xff\xd8 not really a jpeg")
    with pytest.raises(InputError, match="broken.jpg"):
        seg.segment("grabcut", tmp_path / "broken.jpg")


@pytest.mark.parametrize("fill, word", [(0, "empty"), (255, "whole image")])
def test_empty_and_full_masks_are_refused(tmp_path, fill, word):
    Image.fromarray(_textured_photo(_disk())).save(tmp_path / "photo.png")
    Image.fromarray(np.full((HEIGHT, WIDTH), fill, np.uint8)).save(tmp_path / "bad_mask.png")
    with pytest.raises(InputError, match=f"bad_mask.png.*{word}"):
        seg.segment("provided", tmp_path / "photo.png", provided_mask=tmp_path / "bad_mask.png")


def test_save_mask_writes_0_255_png(tmp_path):
    disk = _disk()
    seg.save_mask(disk, tmp_path / "m.png")
    stored = np.asarray(Image.open(tmp_path / "m.png"))
    assert stored.dtype == np.uint8 and set(np.unique(stored)) == {0, 255}
    assert np.array_equal(seg.load_mask(tmp_path / "m.png"), disk)


def test_segment_to_file_tags_item_and_frame(tmp_path):
    (tmp_path / "broken.png").write_bytes(b"garbage")
    with pytest.raises(InputError, match=r"item 'apple_01', frame 'f3': .*broken.png"):
        seg.segment_to_file("grabcut", tmp_path / "broken.png", tmp_path / "m.png", item="apple_01", frame="f3")
    assert not (tmp_path / "m.png").exists()


def test_sam_without_package_or_checkpoint_says_how_to_fix(tmp_path):
    Image.fromarray(_textured_photo(_disk())).save(tmp_path / "photo.png")
    try:
        import segment_anything  # noqa: F401
    except ImportError:
        with pytest.raises(RuntimeError, match="pip install.*checkpoint"):
            seg.segment("sam", tmp_path / "photo.png", params={"checkpoint": str(tmp_path / "sam.pth")})
    else:
        with pytest.raises(InputError, match="sam.pth"):
            seg.segment("sam", tmp_path / "photo.png", params={"checkpoint": str(tmp_path / "sam.pth")})
