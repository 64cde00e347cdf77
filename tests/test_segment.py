"""Segmenters, mask validation and mask files."""

from __future__ import annotations

import re

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from realscale.errors import ConfigError, InputError
from realscale.segment.boxes import parse_box
from realscale.segment.masks import load_mask, save_mask
from realscale.segment.plates import Plate, find_plate, plate_in_photo, widest_plate
from realscale.segment.segmenters import available_segmenters, segment, segment_to_file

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
    assert {"provided", "alpha", "grabcut", "sam"} <= set(available_segmenters())
    with pytest.raises(ConfigError, match="unknown segmenter"):
        segment("nope", "photo.png")


def test_grabcut_finds_a_bright_disk_on_dark_texture(tmp_path):
    disk = _disk()
    Image.fromarray(_textured_photo(disk)).save(tmp_path / "photo.png")
    mask = segment("grabcut", tmp_path / "photo.png")
    assert mask.shape == disk.shape and mask.dtype == bool
    assert _iou(mask, disk) > 0.8
    again = segment("grabcut", tmp_path / "photo.png")
    assert np.array_equal(mask, again)  # deterministic


def test_grabcut_on_off_centre_disk_at_reduced_resolution(tmp_path):
    disk = _disk(centre=(70, 80), radius=40)
    Image.fromarray(_textured_photo(disk, seed=1)).save(tmp_path / "photo.png")
    mask = segment("grabcut", tmp_path / "photo.png", params={"max_side": 128})
    assert mask.shape == disk.shape
    assert _iou(mask, disk) > 0.8


def test_provided_mask_grey_or_rgb(tmp_path):
    disk = _disk()
    Image.fromarray(_textured_photo(disk)).save(tmp_path / "photo.png")
    rgb = np.zeros((HEIGHT, WIDTH, 3), np.uint8)
    rgb[disk] = (0, 0, 3)  # dim blue still counts as foreground
    Image.fromarray(rgb).save(tmp_path / "mask_rgb.png")
    assert np.array_equal(
        segment("provided", tmp_path / "photo.png", provided_mask=tmp_path / "mask_rgb.png"), disk
    )


def test_provided_falls_back_to_alpha(tmp_path):
    disk = _disk()
    rgba = np.dstack([_textured_photo(disk), np.where(disk, 255, 0).astype(np.uint8)])
    Image.fromarray(rgba).save(tmp_path / "photo.png")
    assert np.array_equal(segment("provided", tmp_path / "photo.png"), disk)
    assert np.array_equal(segment("alpha", tmp_path / "photo.png"), disk)


def test_photo_without_alpha_and_without_mask_is_refused(tmp_path):
    Image.fromarray(_textured_photo(_disk())).save(tmp_path / "opaque.png")
    with pytest.raises(InputError, match="opaque.png.*no alpha"):
        segment("provided", tmp_path / "opaque.png")


def test_mask_of_other_size_is_refused(tmp_path):
    Image.fromarray(_textured_photo(_disk())).save(tmp_path / "photo.png")
    Image.fromarray(np.full((10, 10), 255, np.uint8)).save(tmp_path / "small_mask.png")
    with pytest.raises(InputError, match="small_mask.png"):
        segment("provided", tmp_path / "photo.png", provided_mask=tmp_path / "small_mask.png")


def test_undecodable_photo_names_the_file(tmp_path):
    (tmp_path / "broken.jpg").write_bytes(b"\xff\xd8 not really a jpeg")
    with pytest.raises(InputError, match="broken.jpg"):
        segment("grabcut", tmp_path / "broken.jpg")


@pytest.mark.parametrize("fill, word", [(0, "empty"), (255, "whole image")])
def test_empty_and_full_masks_are_refused(tmp_path, fill, word):
    Image.fromarray(_textured_photo(_disk())).save(tmp_path / "photo.png")
    Image.fromarray(np.full((HEIGHT, WIDTH), fill, np.uint8)).save(tmp_path / "bad_mask.png")
    with pytest.raises(InputError, match=f"bad_mask.png.*{word}"):
        segment("provided", tmp_path / "photo.png", provided_mask=tmp_path / "bad_mask.png")


def test_save_mask_writes_0_255_png(tmp_path):
    disk = _disk()
    save_mask(disk, tmp_path / "m.png")
    stored = np.asarray(Image.open(tmp_path / "m.png"))
    assert stored.dtype == np.uint8 and set(np.unique(stored)) == {0, 255}
    assert np.array_equal(load_mask(tmp_path / "m.png"), disk)


def test_segment_to_file_tags_item_and_frame(tmp_path):
    (tmp_path / "broken.png").write_bytes(b"garbage")
    with pytest.raises(InputError, match=r"item 'apple_01', frame 'f3': .*broken.png"):
        segment_to_file("grabcut", tmp_path / "broken.png", tmp_path / "m.png", item="apple_01", frame="f3")
    assert not (tmp_path / "m.png").exists()


def test_sam_without_package_or_checkpoint_says_how_to_fix(tmp_path):
    Image.fromarray(_textured_photo(_disk())).save(tmp_path / "photo.png")
    try:
        import segment_anything  # noqa: F401
    except ImportError:
        with pytest.raises(RuntimeError, match="pip install.*checkpoint"):
            segment("sam", tmp_path / "photo.png", params={"checkpoint": str(tmp_path / "sam.pth")})
    else:
        with pytest.raises(InputError, match="sam.pth"):
            segment("sam", tmp_path / "photo.png", params={"checkpoint": str(tmp_path / "sam.pth")})


# --------------------------------------------------------------------------- real-photo-like scenes

SCENE_H, SCENE_W = 300, 400


def _ellipse(centre, axes, angle_deg=0.0, shape=(SCENE_H, SCENE_W)) -> np.ndarray:
    rows, cols = np.mgrid[: shape[0], : shape[1]].astype(float)
    t = np.deg2rad(angle_deg)
    dx, dy = cols - centre[0], rows - centre[1]
    u, v = dx * np.cos(t) + dy * np.sin(t), -dx * np.sin(t) + dy * np.cos(t)
    return (u / axes[0]) ** 2 + (v / axes[1]) ** 2 <= 1


def _plate_scene(
    seed: int = 0, plate_rgb=(236, 236, 232), food_rgb=(200, 40, 35), shadow: bool = False
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """A rendered top view: a textured food on a plate on wood grain, a grey coin beside; and its true masks.

    ``shadow``: the food casts a shadow on the plate, down and to the right, darker and warmer
    than the plate, as a room's lamp casts it."""
    rng = np.random.default_rng(seed)
    rows, cols = np.mgrid[:SCENE_H, :SCENE_W].astype(float)
    grain = np.sin(cols / 7.0 + 3 * np.sin(rows / 40.0)) * 12 + rng.normal(0, 5, (SCENE_H, SCENE_W))
    photo = np.stack([176 + grain, 124 + 0.8 * grain, 72 + 0.5 * grain], axis=2)  # light wood
    plate = _ellipse((205, 150), (125, 115))
    shade = 1 - 0.08 * ((cols - 205) ** 2 + (rows - 150) ** 2) / 125**2  # plates darken to the rim
    photo[plate] = (np.array(plate_rgb, float)[None, :] * shade[plate][:, None]) + rng.normal(0, 2, (plate.sum(), 1))
    food = _ellipse((215, 140), (62, 44), angle_deg=25)
    cast = plate & _ellipse((240, 165), (62, 44), angle_deg=25) & ~food
    if shadow:
        photo[cast] = photo[cast] * 0.55 + np.array([10.0, 2.0, -12.0])
    spots = rng.normal(0, 14, (SCENE_H, SCENE_W))
    red, green, blue = food_rgb  # a red apple by default
    photo[food] = np.stack([red + spots, green + 0.6 * spots, blue + 0.3 * spots], axis=2)[food]
    coin = _ellipse((40, 250), (16, 16))
    photo[coin] = 165 + rng.normal(0, 6, (coin.sum(), 1))
    photo = np.clip(photo, 0, 255).astype(np.uint8)
    truth = {"food": food, "plate": plate & ~food, "coin": coin}
    return photo, truth | ({"shadow": cast} if shadow else {})


def _bbox(mask: np.ndarray) -> tuple[int, int, int, int]:
    ys, xs = np.nonzero(mask)
    return int(xs.min()), int(ys.min()), int(xs.max()), int(ys.max())


@pytest.fixture
def scene(tmp_path):
    photo, truth = _plate_scene()
    Image.fromarray(photo).save(tmp_path / "scene.png")
    return tmp_path / "scene.png", truth


def test_box_prompt_recovers_the_food(scene):
    path, truth = scene
    x0, y0, x1, y1 = _bbox(truth["food"])
    box = (x0 - 8, y0 - 8, x1 + 8, y1 + 8)
    mask = segment("grabcut", path, box=box)
    assert _iou(mask, truth["food"]) > 0.85
    assert not mask[:, : box[0]].any() and not mask[: box[1]].any()  # outside the box is background


def test_box_prompt_picks_what_it_boxes(scene):
    path, truth = scene
    x0, y0, x1, y1 = _bbox(truth["coin"])
    mask = segment("grabcut", path, box=(x0 - 6, y0 - 6, x1 + 6, y1 + 6))  # the coin, not the food
    assert _iou(mask, truth["coin"]) > 0.7
    assert not (mask & truth["food"]).any()


def test_box_is_scaled_with_the_downsized_photo(scene):
    path, truth = scene
    x0, y0, x1, y1 = _bbox(truth["food"])
    mask = segment("grabcut", path, box=(x0 - 8, y0 - 8, x1 + 8, y1 + 8), params={"max_side": 160})
    assert mask.shape == truth["food"].shape
    assert _iou(mask, truth["food"]) > 0.8


@pytest.mark.parametrize("plate_rgb", [(236, 236, 232), (232, 132, 140)], ids=["white", "red"])
def test_unprompted_grabcut_leaves_plate_and_coin_out(tmp_path, plate_rgb):
    photo, truth = _plate_scene(seed=1, plate_rgb=plate_rgb)
    Image.fromarray(photo).save(tmp_path / "scene.png")
    mask = segment("grabcut", tmp_path / "scene.png")
    assert _iou(mask, truth["food"]) > 0.8
    assert (mask & truth["plate"]).sum() < 0.05 * truth["plate"].sum()
    assert not (mask & truth["coin"]).any()


@pytest.mark.parametrize("food_rgb", [(200, 40, 35), (226, 216, 196)], ids=["red apple", "pale bun"])
def test_unprompted_grabcut_leaves_the_foods_shadow_on_a_white_plate_out(tmp_path, food_rgb):
    photo, truth = _plate_scene(seed=1, food_rgb=food_rgb, shadow=True)
    Image.fromarray(photo).save(tmp_path / "scene.png")
    mask = segment("grabcut", tmp_path / "scene.png")
    assert _iou(mask, truth["food"]) > 0.8  # a food nearly as light as the plate is no shadow
    assert (mask & truth["shadow"]).sum() < 0.1 * truth["shadow"].sum()
    if food_rgb == (200, 40, 35):  # without the shadow test, GrabCut takes the shadow as food
        unchecked = segment("grabcut", tmp_path / "scene.png", params={"shadow_chroma": 0.0})
        assert (unchecked & truth["shadow"]).sum() > 0.5 * truth["shadow"].sum()


def test_unprompted_grabcut_masks_the_food_on_the_plate_its_chooser_picks(tmp_path):
    photo, truth = _plate_scene(seed=1)
    path = tmp_path / "scene.png"
    Image.fromarray(photo).save(path)
    offered = []

    def widest(candidates):
        offered.append(len(candidates))
        return widest_plate(candidates)

    default = segment("grabcut", path)
    assert np.array_equal(segment("grabcut", path, params={"choose_plate": widest}), default)
    assert offered and offered[0] >= 1

    def the_table(candidates):  # a chooser that takes the wood around the plate for the plate
        wood = ~widest_plate(candidates).ellipse
        return Plate(np.array([12.0, 30.0]), 10.0, 60.0, wood, float(max(wood.shape)))

    wrong = segment("grabcut", path, params={"choose_plate": the_table})
    assert (wrong & truth["plate"]).sum() > 0.5 * truth["plate"].sum()  # the white plate then differs from "the plate"
    assert (default & truth["plate"]).sum() < 0.05 * truth["plate"].sum()


def test_find_plate_finds_the_plate_ellipse(scene):
    path, truth = scene
    plate = find_plate(np.asarray(Image.open(path)))
    assert plate is not None
    assert _iou(plate.ellipse, truth["plate"] | truth["food"]) > 0.9


@pytest.mark.parametrize("plate_rgb, white", [((236, 236, 232), True), ((232, 132, 140), False)], ids=["white", "red"])
def test_plate_in_photo_gives_the_full_size_ellipse_and_its_colour(tmp_path, plate_rgb, white):
    photo, truth = _plate_scene(seed=2, plate_rgb=plate_rgb)
    Image.fromarray(photo).save(tmp_path / "scene.png")
    mask, is_white = plate_in_photo(tmp_path / "scene.png")  # found at 320 px, upsampled
    assert mask.shape == truth["food"].shape and is_white is white
    assert _iou(mask, truth["plate"] | truth["food"]) > 0.9


def test_staging_names_the_known_plate_by_its_colour_and_writes_black_without_one(tmp_path):
    from realscale.adapters import stage
    from realscale.layout import ItemFiles
    from realscale.references import load_references

    frames, truths = [], []
    for k, rgb in enumerate([(236, 236, 232), (232, 132, 140)]):
        photo, truth = _plate_scene(seed=3 + k, plate_rgb=rgb)
        Image.fromarray(photo).save(tmp_path / f"src{k}.png")
        x0, y0, x1, y1 = _bbox(truth["food"])
        frames.append({"frame_id": f"f0{k}", "source_photo": str(tmp_path / f"src{k}.png"), "source_mask": "",
                       "food_box": f"{x0 - 8},{y0 - 8},{x1 + 8},{y1 + 8}",
                       "plate_objects": "white:plate_ecustfd_white,coloured:plate_ecustfd_red"})
        truths.append(truth)
    frames.append({**frames[0], "frame_id": "f02", "plate_objects": ""})  # names no known plate
    files = ItemFiles("", *([str(tmp_path / f"{kind}/f0{k}.png") for k in range(3)] for kind in ("p", "m", "pm")))
    records = stage.stage_photos("x_1", frames, files, log=lambda *_: None)
    assert [r["plate_object"] for r in records] == ["plate_ecustfd_white", "plate_ecustfd_red", ""]
    assert [r["plate_mask"] for r in records] == [files.plate_masks[0], files.plate_masks[1], ""]
    for k in range(2):
        plate = np.asarray(Image.open(files.plate_masks[k])) > 127
        assert _iou(plate, truths[k]["plate"] | truths[k]["food"]) > 0.9
    assert not np.asarray(Image.open(files.plate_masks[2])).any()  # written, all black
    # The sheets give a known plate its diameter from the reference-object table.
    meta = {"item_id": "x_1", "mesh": "", "volume_ml": 100.0, "frames": records}
    items = pd.DataFrame([{"item_id": "x_1", "category": "apple", "split": "test", "gt_volume_ml": 100.0,
                           "density_g_per_ml": float("nan"), "kcal_per_g": float("nan"), "food_code": "", "flag": ""}])
    from realscale.foods import load_foods

    _, sheet = stage.build_adapter_sheets(items, [meta], load_foods("config/foods.csv"),
                                          load_references("config/reference_objects.csv"))
    assert sheet.plate_diameter_m.tolist()[:2] == [0.207, 0.187] and np.isnan(sheet.plate_diameter_m.iloc[2])


def test_a_malformed_plate_objects_entry_is_refused():
    from realscale.adapters import stage

    assert stage.parse_plate_objects("white:a, coloured:b") == {"white": "a", "coloured": "b"}
    with pytest.raises(InputError, match="'blue:c'"):
        stage.parse_plate_objects("white:a,blue:c")


@pytest.mark.parametrize(
    "box, words",
    [((500, 20, 600, 80), "outside"), ((-50, -50, -1, -1), "outside"), ((50, 50, 50, 90), "zero area")],
)
def test_bad_box_names_the_photo(scene, box, words):
    path, _ = scene
    with pytest.raises(InputError, match=f"scene.png.*{words}|{words}.*scene.png"):
        segment("grabcut", path, box=box)


def test_tiny_box_prompt_error_names_photo_and_box(scene):
    path, _ = scene
    with pytest.raises(InputError, match=r"food box \(10, 10, 12, 12\)") as caught:
        segment("grabcut", path, box=(10, 10, 12, 12))
    assert "scene.png" in str(caught.value)


def test_segment_to_file_passes_the_box(scene, tmp_path):
    path, truth = scene
    x0, y0, x1, y1 = _bbox(truth["food"])
    segment_to_file("grabcut", path, tmp_path / "m.png", box=(x0 - 8, y0 - 8, x1 + 8, y1 + 8))
    assert _iou(load_mask(tmp_path / "m.png"), truth["food"]) > 0.85
    with pytest.raises(InputError, match=r"item 'it', frame 'f': .*zero area"):
        segment_to_file("grabcut", path, tmp_path / "n.png", box=(5, 5, 5, 5), item="it", frame="f")


@pytest.mark.parametrize(
    "text, box",
    [("", None), ("  ", None), (None, None), ("1,2,3,4", (1, 2, 3, 4)), (" 10.6, 20 ,30,40.2 ", (11, 20, 30, 40))],
)
def test_parse_box(text, box):
    assert parse_box(text) == box


@pytest.mark.parametrize("text", ["1,2,3", "a,b,c,d", "1;2;3;4", "1,2,3,nan", "1,2,3,4,5"])
def test_parse_box_refuses_malformed_text(text):
    with pytest.raises(InputError, match=re.escape(repr(text))):
        parse_box(text)
