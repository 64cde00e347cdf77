"""The ECUSTFD adapter on a tiny copy of its layout (tests/adapter_layouts.py: make_ecustfd)."""

from __future__ import annotations

import os
import time
from pathlib import Path

import pandas as pd
import pytest

import adapter_layouts as layouts
from realscale import adapters
from realscale.adapters import ScanSettings, ecustfd
from realscale.adapters.base import SOURCE_FRAME_COLUMNS, SOURCE_ITEM_COLUMNS
from realscale.errors import ConfigError, InputError

SETTINGS = ScanSettings(frames_per_item=4, seed=0)
SKIPPING = ScanSettings(frames_per_item=4, seed=0, skip_invalid=True)
KEPT = ["apple001", "apple002", "egg002", "mango007", "pear001", "qiwi001"]


def box(values) -> str:
    return ",".join(str(v) for v in values)


def food_box(shot: int) -> str:
    x0, y0, x1, y1 = layouts.ECUSTFD_FOOD_BOX
    return box((x0 + shot, y0, x1 + shot, y1))


def scan(root: Path, settings: ScanSettings = SETTINGS, **cfg) -> tuple[adapters.DatasetScan, list[str]]:
    logged: list[str] = []
    found = adapters.scan("ecustfd", {"root": str(root), **cfg}, settings, log=logged.append)
    return found, logged


@pytest.fixture
def root(tmp_path) -> Path:
    return layouts.make_ecustfd(tmp_path / "ecustfd")


def test_one_item_per_food_with_the_workbook_volume_and_density(root):
    found, _ = scan(root)
    items = found.items.set_index("item_id")
    assert list(found.items.columns) == SOURCE_ITEM_COLUMNS
    assert sorted(items.index) == KEPT
    for item in KEPT:
        volume, mass = layouts.ECUSTFD_ITEMS[item][:2]
        assert items.loc[item, "gt_volume_ml"] == volume  # the workbook's numbers are mL despite its mm^3 header
        assert items.loc[item, "density_g_per_ml"] == pytest.approx(mass / volume)
    # qiwi is kiwi in config/foods.csv; ids keep the dataset's spelling.
    assert items.loc["qiwi001", "category"] == "kiwi"
    assert items.loc["apple001", "category"] == "apple"
    assert set(items.dataset) == {"ecustfd"} and set(items.source_mesh) == {""}
    assert "ecustfd" in adapters.available_adapters()


def test_frames_take_top_and_side_in_turn_with_their_boxes(root):
    found, _ = scan(root)
    frames = found.frames
    assert list(frames.columns) == SOURCE_FRAME_COLUMNS
    assert frames.groupby("item_id").size().to_dict() == {item: 4 for item in KEPT}
    for item, group in frames.groupby("item_id"):
        assert list(group.frame_id) == ["f00", "f01", "f02", "f03"]
        assert list(group.view) == ["top", "side", "top", "side"], item
    by_stem = frames.set_index("source_frame")
    # apple001T(1) shows two foods, so apple001's top frames are T(2), T(3); S(3) of apple002 is spare.
    assert list(frames[frames.item_id == "apple001"].source_frame) == [
        "apple001T(2)",
        "apple001S(1)",
        "apple001T(3)",
        "apple001S(2)",
    ]
    assert "apple002S(3)" not in set(frames.source_frame)
    # egg002's lower-case "s" is a side view, in natural order after S(1).
    assert list(frames[frames.item_id == "egg002"].source_frame) == [
        "egg002T(1)",
        "egg002S(1)",
        "egg002T(2)",
        "egg002s(2)",
    ]
    assert by_stem.loc["qiwi001T(2)", "food_box"] == food_box(2)
    assert by_stem.loc["qiwi001T(2)", "ref_object"] == "coin_cny_1yuan"
    assert by_stem.loc["qiwi001T(2)", "ref_box"] == box(layouts.ECUSTFD_COIN_BOX)
    assert Path(by_stem.loc["qiwi001T(2)", "source_photo"]) == root / "JPEGImages" / "qiwi001T(2).JPG"
    # No coin in its XML: the frame stays, with no reference; no XML at all: no boxes either.
    assert (
        by_stem.loc["apple002T(2)", "food_box"],
        by_stem.loc["apple002T(2)", "ref_object"],
        by_stem.loc["apple002T(2)", "ref_box"],
    ) == (food_box(2), "", "")
    assert (
        by_stem.loc["apple002S(2)", "view"],
        by_stem.loc["apple002S(2)", "food_box"],
        by_stem.loc["apple002S(2)", "ref_box"],
    ) == ("side", "", "")
    assert set(frames.source_mask) == {""} and set(frames.source_camera) == {""}


def test_odd_frame_counts_and_one_view(root):
    found, _ = scan(root, ScanSettings(frames_per_item=3))
    assert set(found.frames.groupby("item_id").view.apply(tuple)) == {("top", "side", "top")}
    found, _ = scan(root, ScanSettings(frames_per_item=2), views=["side"])
    assert set(found.frames.view) == {"side"}
    assert list(found.frames[found.frames.item_id == "apple002"].source_frame) == ["apple002S(1)", "apple002S(2)"]
    with pytest.raises(ConfigError, match="views"):
        scan(root, views=["front"])


def test_the_datasets_own_split_and_an_item_in_both_lists(root):
    found, logged = scan(root)
    split = dict(zip(found.items.item_id, found.items.split))
    assert split == {
        "apple001": "train",
        "qiwi001": "train",
        "mango007": "train",
        "apple002": "test",
        "egg002": "test",
        "pear001": "test",
    }
    assert any("1 item(s) have photos in both test.txt and trainval.txt, put in test: ['pear001']" in m for m in logged)


def test_split_file_and_test_items_override_the_datasets_split(root, tmp_path):
    split_file = tmp_path / "test_ids.txt"
    split_file.write_text("apple001\nqiwi001\n")
    found, _ = scan(root, split_file=str(split_file))
    assert sorted(found.items.item_id[found.items.split == "test"]) == ["apple001", "qiwi001"]
    found, _ = scan(root, test_items=1)  # stratified: only apple has two items to hold one out from
    assert list(found.items.split[found.items.category == "apple"].sort_values()) == ["test", "train"]
    assert (found.items.split == "test").sum() == 1
    # The override needs no split lists.
    for name in ("test", "trainval"):
        (root / "ImageSets" / "Main" / f"{name}.txt").unlink()
    assert len(scan(root, test_items=1)[0].items) == len(KEPT)
    with pytest.raises(InputError, match="test.txt"):
        scan(root)


def test_mixed_photos_are_left_out_and_counted(root):
    found, logged = scan(root)
    assert "mix001" not in set(found.items.item_id)
    assert not found.frames.source_frame.str.startswith("mix").any()
    assert "apple001T(1)" not in set(found.frames.source_frame)  # two food boxes in an apple photo
    # mix001T(1), mix001S(1) by name, apple001T(1) by its XML; the workbook's two mix rows unused.
    note = "3 photo(s) of two foods (mix*, or two food boxes) left out; 2 workbook row(s) of mixed plates unused"
    assert note in found.notes and note in logged
    assert "mix001" not in set(found.skipped.item_id)


def test_an_implausible_density_is_flagged_not_dropped(root):
    found, logged = scan(root)
    flags = dict(zip(found.items.item_id, found.items.flag))
    assert flags.pop("mango007") == "implausible density 1.42 g/mL (mass 70.9 g / volume 50 mL)"
    assert set(flags.values()) == {""}  # egg002 at 1.24 g/mL is below the default 1.3
    assert any(m.startswith("1 item(s) flagged for a density above 1.3 g/mL") for m in logged)
    found, _ = scan(root, max_density_g_per_ml=1.2)
    assert sorted(found.items.item_id[found.items.flag != ""]) == ["egg002", "mango007"]
    found, _ = scan(root, include_flagged=False)
    assert "mango007" not in set(found.items.item_id)
    skipped = found.skipped.set_index("item_id")
    assert "implausible density 1.42" in skipped.loc["mango007", "reason"]
    assert "include_flagged" in skipped.loc["mango007", "reason"]


def test_a_food_not_in_the_workbook_is_a_logged_skip(root):
    found, logged = scan(root)  # not an error, even without dataset.skip_invalid
    skipped = found.skipped.set_index("item_id")
    assert sorted(skipped.index) == ["banana001", "tomato001"]
    assert "no row in" in skipped.loc["banana001", "reason"] and "density.xls" in skipped.loc["banana001", "reason"]
    # tomato001's XML names a durian, which the workbook does not list for it.
    assert skipped.loc["tomato001", "path"] == str(root / "Annotations" / "tomato001T(1).xml")
    assert "'durian'" in skipped.loc["tomato001", "reason"]
    assert any("left out: item 'banana001'" in m for m in logged)
    assert found.notes[0].endswith("24 frames, 2 skipped")
    assert not {"banana001", "tomato001"} & set(found.frames.item_id)


def test_a_workbook_row_without_photos_is_a_logged_skip(root):
    found, logged = scan(root)
    assert "lemon009" not in set(found.items.item_id)
    assert any("1 workbook row(s)" in m and "have no photos" in m and "lemon009" in m for m in logged)


def test_a_box_of_zero_area_names_the_xml_and_skip_invalid_skips_the_item(tmp_path):
    root = layouts.make_ecustfd(tmp_path / "ecustfd", zero_box="qiwi001")
    xml = root / "Annotations" / "qiwi001T(1).xml"
    with pytest.raises(InputError) as caught:
        scan(root)
    assert caught.value.path == str(xml) and caught.value.item == "qiwi001"
    assert str(xml) in str(caught.value) and "no area" in str(caught.value)
    found, logged = scan(root, SKIPPING)
    assert "qiwi001" not in set(found.items.item_id) and len(found.items) == len(KEPT) - 1
    assert found.skipped.set_index("item_id").loc["qiwi001", "path"] == str(xml)
    assert any("skipped (dataset.skip_invalid)" in m and "qiwi001" in m for m in logged)


def test_too_few_photos_names_the_item_and_folder(tmp_path):
    root = layouts.make_ecustfd(tmp_path / "ecustfd", few_photos="egg002")
    with pytest.raises(InputError) as caught:
        scan(root)
    assert caught.value.item == "egg002"
    assert "has 3 photo(s)" in str(caught.value) and str(root / "JPEGImages") in str(caught.value)
    found, _ = scan(root, SKIPPING)
    assert "egg002" not in set(found.items.item_id) and "egg002" in set(found.skipped.item_id)


def test_a_box_past_the_edge_is_cut_to_the_photo(root):
    width, height = layouts.ECUSTFD_SIZE
    layouts._voc(
        root / "Annotations" / "qiwi001T(1).xml",
        "qiwi001T(1)",
        [("qiwi", (70, -3, width + 9, 50)), ("coin", layouts.ECUSTFD_COIN_BOX)],
    )
    found, logged = scan(root)
    assert found.frames.set_index("source_frame").loc["qiwi001T(1)", "food_box"] == box((70, 0, width, 50))
    assert "1 photo(s) with a box reaching past the photo's edge, cut to it" in logged


def test_only_the_picked_photos_annotations_are_read(root):
    # A damaged XML of a photo the picker never reaches does not stop the scan
    # (it reads about frames_per_item XMLs per item).
    (root / "Annotations" / "apple002S(3).xml").write_text("<annotation><object>")
    found, _ = scan(root)
    assert "apple002" in set(found.items.item_id)
    (root / "Annotations" / "apple002S(1).xml").write_text("<annotation><object>")
    with pytest.raises(InputError, match=r"cannot parse annotation .*apple002S\(1\)\.xml"):
        scan(root)


def test_the_workbook_reader(root):
    rows, mixed = ecustfd.read_workbook(root / "density.xls")
    assert len(mixed) == 2 and all(row.item_id.startswith("mix") and row.volume_ml > 0 for row in mixed)
    assert rows["apple001"].volume_ml == 310.0 and rows["apple001"].mass_g == 244.5 and rows["apple001"].food == "apple"
    assert rows["qiwi001"].food == "qiwi" and "lemon009" in rows and "mix001" not in rows
    (root / "density.xls").write_bytes(b"not a workbook")
    with pytest.raises(InputError, match="cannot read workbook"):
        ecustfd.read_workbook(root / "density.xls")


def test_ecustfd_has_no_mesh_so_no_oracle():
    assert not adapters.has("ecustfd", "mesh") and adapters.has("ecustfd", "plates")
    with pytest.raises(ConfigError, match="oracle"):
        adapters.check_reconstructors(["ecustfd"], ["silhouette", "oracle"])


def test_photos_csv_passes_boxes_views_and_reference_objects(tmp_path):
    csv = layouts.photos_csv(tmp_path)
    table = pd.read_csv(csv, dtype=str, keep_default_na=False)
    table["box"] = "3,4,20.4,22"
    table["view"] = "top"
    table["ref_object"] = "coin_eur_1"
    table["ref_box"] = "0,0,5,5"
    table.to_csv(csv, index=False)
    found = adapters.scan("photos_csv", {"csv": str(csv)}, ScanSettings(frames_per_item=2, test_fraction=0.5))
    assert list(found.frames.columns) == SOURCE_FRAME_COLUMNS
    assert set(found.frames.food_box) == {"3,4,20,22"} and set(found.frames.view) == {"top"}
    assert set(found.frames.ref_object) == {"coin_eur_1"} and set(found.frames.ref_box) == {"0,0,5,5"}
    assert set(found.items.flag) == {""}
    table["box"] = "5,5,5,9"  # no area
    table.to_csv(csv, index=False)
    with pytest.raises(InputError, match=r"box '5,5,5,9' in .*photos\.csv has no area"):
        adapters.scan("photos_csv", {"csv": str(csv)}, ScanSettings(frames_per_item=2, test_fraction=0.5))


def test_other_adapters_give_no_flag_and_no_frame_details(tmp_path):
    found = adapters.scan(
        "metafood3d",
        {"root": str(layouts.metafood3d(tmp_path))},
        ScanSettings(frames_per_item=2, test_fraction=0.5),
        log=lambda m: None,
    )
    assert set(found.items.flag) == {""}
    assert set(found.frames[["view", "food_box", "ref_object", "ref_box"]].stack()) == {""}


def test_photos_csv_without_the_optional_columns_gives_empty_details(tmp_path):
    found = adapters.scan(
        "photos_csv", {"csv": str(layouts.photos_csv(tmp_path))}, ScanSettings(frames_per_item=2, test_fraction=0.5)
    )
    for column in ("view", "food_box", "ref_object", "ref_box"):
        assert set(found.frames[column]) == {""}, column


@pytest.mark.skipif(
    not os.environ.get("REALSCALE_ECUSTFD_ROOT"), reason="set REALSCALE_ECUSTFD_ROOT to the real ECUSTFD folder"
)
def test_the_real_dataset_scans_quickly():
    start = time.perf_counter()
    found = adapters.scan("ecustfd", {"root": os.environ["REALSCALE_ECUSTFD_ROOT"]}, SETTINGS, log=lambda m: None)
    elapsed = time.perf_counter() - start
    assert len(found.items) == 146 and set(found.items.split) == {"train", "test"}
    assert set(found.frames.groupby("item_id").view.apply(tuple)) == {("top", "side", "top", "side")}
    assert elapsed < 5.0, elapsed
