"""The per-item input gate: what each check records, and how the sheets gate on it."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest
import trimesh
from PIL import Image

from realscale.checks import check_item, gate_items, problems_of, refuse, write_usable_items
from realscale.errors import InputError


@pytest.fixture
def good_item(tmp_path):
    photo = tmp_path / "photo.png"
    Image.fromarray(np.full((32, 32, 3), 120, np.uint8)).save(photo)
    mask = np.zeros((32, 32), np.uint8)
    mask[8:24, 8:24] = 255
    mask_path = tmp_path / "mask.png"
    Image.fromarray(mask).save(mask_path)
    mesh = tmp_path / "mesh.ply"
    trimesh.creation.icosphere(subdivisions=2, radius=0.03).export(mesh)
    return {"photo": photo, "mask": mask_path, "mesh": mesh}


def _check(paths):
    return check_item("apple_000", ["f00"], [str(paths["photo"])], [str(paths["mask"])], str(paths["mesh"]))


def test_good_inputs_pass(good_item):
    record = _check(good_item)
    assert record["ok"] and record["problems"] == []


@pytest.mark.parametrize(
    "fault, key, expected",
    [
        ("garbage", "photo", "cannot decode image"),
        ("truncated", "photo", "cannot decode image"),
        ("empty", "mask", "empty (0 bytes)"),
        ("all_white", "mask", "covers the whole image"),
        ("all_black", "mask", "is empty"),
        ("garbage", "mesh", "cannot read mesh"),
        ("holes", "mesh", "not watertight"),
    ],
)
def test_each_fault_is_recorded_with_its_file(good_item, fault, key, expected):
    path = good_item[key]
    if fault == "garbage":
        path.write_bytes(b"\x00not a real file\xff" * 50)
    elif fault == "truncated":
        path.write_bytes(path.read_bytes()[:60])
    elif fault == "empty":
        path.write_bytes(b"")
    elif fault in ("all_white", "all_black"):
        Image.fromarray(np.full((32, 32), 255 if fault == "all_white" else 0, np.uint8)).save(path)
    elif fault == "holes":
        sphere = trimesh.creation.icosphere(subdivisions=2, radius=0.03)
        sphere.update_faces(np.arange(len(sphere.faces)) % 7 != 0)
        sphere.export(path)
    record = _check(good_item)
    assert not record["ok"]
    [problem] = record["problems"]
    assert expected in problem["message"]
    assert problem["path"] == str(path)
    assert problem["item_id"] == "apple_000"


def _sheets():
    items = pd.DataFrame({"item_id": ["a_0", "a_1", "b_0"], "category": ["a", "a", "b"], "split": ["train", "test", "test"]})
    frames = pd.DataFrame({"item_id": ["a_0", "a_1", "b_0"], "frame_id": ["f00"] * 3})
    bad = {"item_id": "a_1", "ok": False, "problems": [
        {"item_id": "a_1", "frame_id": "f00", "path": "data/a_1/photos/f00.png", "message": "cannot decode image"}]}
    records = [{"item_id": "a_0", "ok": True, "problems": []}, bad, {"item_id": "b_0", "ok": True, "problems": []}]
    return items, frames, records


def test_strict_mode_refuses_naming_every_problem_and_file():
    items, frames, records = _sheets()
    refuse(problems_of(records[:1]))  # nothing wrong: no error
    with pytest.raises(InputError) as err:
        gate_items(items, frames, records, skip_invalid=False)
    assert "item 'a_1' frame 'f00'" in str(err.value)
    assert "data/a_1/photos/f00.png" in str(err.value) and "skip_invalid" in str(err.value)
    assert err.value.path == "data/a_1/photos/f00.png" and err.value.item == "a_1"


def test_gate_excludes_and_lists_the_bad_item():
    items, frames, records = _sheets()
    lines = []
    kept_items, kept_frames, excluded = gate_items(items, frames, records, skip_invalid=True, log=lines.append)
    assert list(kept_items.item_id) == ["a_0", "b_0"]
    assert list(kept_frames.item_id) == ["a_0", "b_0"]
    assert excluded.to_dict("records") == [
        {"item_id": "a_1", "category": "a", "split": "test", "frame_id": "f00",
         "path": "data/a_1/photos/f00.png", "reason": "cannot decode image"}
    ]
    assert any("a_1" in line for line in lines)


def test_checked_items_rereads_only_what_changed(good_item, tmp_path):
    from realscale.checks import checked_items

    item = {"item_id": "apple_000", "frame_ids": ["f00"], "photos": [str(good_item["photo"])],
            "masks": [str(good_item["mask"])], "gt_mesh": str(good_item["mesh"])}
    records = tmp_path / "checks"
    lines: list[str] = []
    first = checked_items([item], records, "v1", log=lines.append)
    assert first[0]["ok"] and lines[-1].startswith("input checks: 1 item(s) read, 0 unchanged")
    # Unchanged files and version: the record is reused, not re-read.
    assert checked_items([item], records, "v1", log=lines.append) == first
    assert lines[-1].startswith("input checks: 0 item(s) read, 1 unchanged")
    # A corrupted photo (new size and time) is read again and its problem recorded.
    good_item["photo"].write_bytes(b"not a png")
    again = checked_items([item], records, "v1", log=lines.append)
    assert not again[0]["ok"] and again[0]["problems"][0]["path"] == str(good_item["photo"])
    assert lines[-1].startswith("input checks: 1 item(s) read")
    # New check code (another version) re-reads every item.
    checked_items([item], records, "v2", log=lines.append)
    assert lines[-1].startswith("input checks: 1 item(s) read")
    # A damaged record is not trusted: the item is read again and its record rewritten.
    (records / "apple_000.json").write_text("{not json")
    assert checked_items([item], records, "v2", log=lines.append)[0]["problems"]
    assert lines[-1].startswith("input checks: 1 item(s) read")


def test_checked_items_records_a_missing_file(good_item, tmp_path):
    from realscale.checks import checked_items
    from realscale.layout import gate_paths

    missing = str(tmp_path / "nowhere.png")
    item = {"item_id": "apple_000", "frame_ids": ["f00"], "photos": [missing]}
    assert gate_paths(item) == [missing]
    record = checked_items([item], tmp_path / "checks", "v1", log=lambda _: None)[0]
    assert not record["ok"] and record["problems"][0]["path"] == missing and record["files"] == {missing: None}


def test_usable_items_keep_each_gated_item_with_its_split(tmp_path):
    sheet = tmp_path / "items.csv"
    pd.DataFrame(
        {"item_id": ["a_1", "007", "b_2"], "split": ["train", "test", "test"], "category": ["a", "a", "b"]}
    ).to_csv(sheet, index=False)
    out = tmp_path / "usable.csv"
    assert write_usable_items(sheet, out) == 3
    usable = pd.read_csv(out, dtype=str)
    assert list(usable.columns) == ["item_id", "split"]
    assert usable.values.tolist() == [["a_1", "train"], ["007", "test"], ["b_2", "test"]]  # "007" stays text
