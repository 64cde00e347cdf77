"""Photos as phones and other programs write them: every one is read as a viewer shows it."""

import numpy as np
import pytest
from PIL import Image

from realscale.errors import InputError
from realscale.estimate.prepare import prepare_photo
from realscale.user_inputs import discover_inputs
from realscale.io import image_size, load_image
from realscale.segment.boxes import boxes_from_file

RED, BLUE = (220, 30, 30), (30, 30, 220)


def stored_sideways(path, orientation=6, size=(160, 120), fmt="JPEG"):
    """A landscape file whose EXIF says: turn me a quarter (6: clockwise) to display me.

    Stored, the red block is top-left and the blue one bottom-left; a viewer shows a portrait
    photo with red top-right and blue top-left.
    """
    pixels = np.full((size[1], size[0], 3), 200, np.uint8)
    pixels[:30, :40] = RED
    pixels[-30:, :40] = BLUE
    exif = Image.Exif()
    exif[0x0112] = orientation
    Image.fromarray(pixels).save(path, format=fmt, exif=exif.tobytes(), quality=95)


def colour_near(pixel, colour, tol=40):
    return bool(np.all(np.abs(pixel.astype(int) - np.array(colour)) < tol))


def test_exif_orientation_is_applied_to_pixels_size_and_prepared_photo(tmp_path):
    photo = tmp_path / "portrait.jpg"
    stored_sideways(photo)
    pixels = load_image(photo)
    assert pixels.shape == (160, 120, 3)  # portrait, as displayed
    assert colour_near(pixels[10, -10], RED) and colour_near(pixels[10, 10], BLUE)
    assert image_size(photo) == (120, 160)
    meta = prepare_photo(str(photo), str(tmp_path / "photo.png"))
    assert meta["original_size"] == [120, 160]
    assert Image.open(tmp_path / "photo.png").size == (120, 160)
    # a box drawn on the photo as a viewer shows it lands on the same pixels of the prepared photo
    box = tmp_path / "portrait.box.txt"
    box.write_text("90,0,120,40")
    [(x0, y0, x1, y1)] = boxes_from_file(str(box), meta["original_size"], image_size(tmp_path / "photo.png"))
    assert colour_near(load_image(tmp_path / "photo.png")[int((y0 + y1) / 2), int((x0 + x1) / 2)], RED)


@pytest.mark.parametrize("orientation, corner", [(3, (-10, -10)), (8, (-10, 10))])
def test_other_orientations_turn_the_red_corner_where_a_viewer_shows_it(tmp_path, orientation, corner):
    photo = tmp_path / "photo.jpg"
    stored_sideways(photo, orientation=orientation)
    pixels = load_image(photo)
    assert pixels.shape[:2] == ((120, 160) if orientation == 3 else (160, 120))
    assert colour_near(pixels[corner], RED)


def test_a_huge_portrait_photo_is_downscaled_upright(tmp_path):
    photo = tmp_path / "big.jpg"
    stored_sideways(photo, size=(4000, 3000))
    meta = prepare_photo(str(photo), str(tmp_path / "photo.png"), max_side=1024)
    assert meta["original_size"] == [3000, 4000]
    assert "downscaled from 3000x4000" in meta["note"]
    assert Image.open(tmp_path / "photo.png").size == (768, 1024)


def test_heic_is_read_and_discovered(tmp_path):
    pytest.importorskip("pillow_heif")
    pixels = np.full((48, 64, 3), BLUE, np.uint8)
    pixels[:, 32:] = RED
    Image.fromarray(pixels).save(tmp_path / "lunch.heic", quality=95)
    assert discover_inputs(str(tmp_path))[0] == {"lunch": str(tmp_path / "lunch.heic")}
    decoded = load_image(tmp_path / "lunch.heic")
    assert decoded.shape == (48, 64, 3)
    assert colour_near(decoded[24, 8], BLUE) and colour_near(decoded[24, 56], RED)


def test_cmyk_and_greyscale_photos_come_out_rgb(tmp_path):
    Image.new("RGB", (32, 24), RED).convert("CMYK").save(tmp_path / "print.jpg", quality=95)
    assert colour_near(load_image(tmp_path / "print.jpg")[12, 16], RED)
    Image.new("L", (32, 24), 90).save(tmp_path / "grey.jpg", quality=95)
    grey = load_image(tmp_path / "grey.jpg")
    assert grey.shape == (24, 32, 3) and abs(int(grey[12, 16, 0]) - 90) <= 2


def test_sixteen_bit_grey_is_scaled_not_clipped(tmp_path):
    ramp = np.linspace(0, 65535, 64).astype(np.uint16).reshape(1, 64).repeat(8, axis=0)
    Image.fromarray(ramp).save(tmp_path / "deep.png")
    assert Image.open(tmp_path / "deep.png").mode.startswith("I")
    decoded = load_image(tmp_path / "deep.png", mode="L")
    np.testing.assert_allclose(decoded[0].astype(float), ramp[0] / 257.0, atol=1.0)


@pytest.mark.parametrize("fmt, suffix", [("JPEG", "jpg"), ("PNG", "png")])
def test_a_truncated_photo_is_refused_naming_it(tmp_path, fmt, suffix):
    whole = tmp_path / f"whole.{suffix}"
    noise = np.random.default_rng(0).integers(0, 255, (200, 200, 3), dtype=np.uint8)
    Image.fromarray(noise).save(whole, format=fmt)
    cut = tmp_path / f"cut.{suffix}"
    cut.write_bytes(whole.read_bytes()[: whole.stat().st_size // 2])
    with pytest.raises(InputError, match=f"cut.{suffix}"):
        prepare_photo(str(cut), str(tmp_path / "out.png"))
    assert not (tmp_path / "out.png").exists()
