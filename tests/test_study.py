"""The study table: gathered once from the per-item files, read back row for row by train and predict."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pandas as pd
import pytest
from PIL import Image

from realscale import extents, references, study
from realscale.dataset import recon_frames
from realscale.errors import InputError
from realscale.method_study import load_study

DIM, VIEWS, SEED = 4, 3, 0
# item: (split, category, gt mL, food side px per frame)
ITEMS = {"a0": ("train", "apple", 200.0, (20, 24)), "b0": ("test", "apple", 150.0, (16, 18))}


def _files(tmp_path: Path, items=ITEMS) -> dict:
    """Sheets, features, sidecars and masks in the workflow's layout; the arrays written, by key."""
    rng = np.random.default_rng(3)
    item_rows, frame_rows = [], []
    paths = {"photo_features": [], "render_features": [], "sidecars": [], "masks": []}
    written = {"photo": {}, "render": {}, "v_recon": {}}
    for item, (split, category, gt, sides) in items.items():
        item_rows.append({"item_id": item, "category": category, "split": split, "gt_volume_ml": gt})
        frames = [f"f{n:02d}" for n in range(len(sides))]
        photos = rng.normal(size=(len(frames), DIM)).astype(np.float32)
        for frame, side, row in zip(frames, sides, photos):
            view = "top" if frame == "f00" else "side"
            frame_rows.append({"item_id": item, "frame_id": frame, "view": view, "ref_object": "coin_cny_1yuan",
                               "ref_box": "2,2,12,12", "ref_size_m": 0.025})
            mask = np.zeros((64, 64), np.uint8)
            mask[20:20 + side, 30:30 + side] = 255
            (tmp_path / "masks" / item).mkdir(parents=True, exist_ok=True)
            Image.fromarray(mask).save(tmp_path / "masks" / item / f"{frame}.png")
            paths["masks"].append(str(tmp_path / "masks" / item / f"{frame}.png"))
            written["photo"][(item, frame)] = row
        (tmp_path / "photos").mkdir(exist_ok=True)
        np.save(tmp_path / "photos" / f"{item}.npy", photos)
        paths["photo_features"].append(str(tmp_path / "photos" / f"{item}.npy"))
        recon = recon_frames(item, frames, 1, SEED)
        renders = rng.normal(size=(len(recon), VIEWS, DIM)).astype(np.float32)
        (tmp_path / "renders").mkdir(exist_ok=True)
        np.save(tmp_path / "renders" / f"{item}.npy", renders)
        paths["render_features"].append(str(tmp_path / "renders" / f"{item}.npy"))
        for frame, render in zip(recon, renders):
            (tmp_path / "meshes" / item).mkdir(parents=True, exist_ok=True)
            sidecar = tmp_path / "meshes" / item / f"{frame}.json"
            v = float(rng.uniform(50, 300))
            sidecar.write_text(json.dumps({"V_recon": v}))
            paths["sidecars"].append(str(sidecar))
            written["render"][(item, frame)] = render
            written["v_recon"][(item, frame)] = v
    pd.DataFrame(item_rows).to_csv(tmp_path / "items.csv", index=False)
    pd.DataFrame(frame_rows).to_csv(tmp_path / "frames.csv", index=False)
    return {"sheets": (str(tmp_path / "items.csv"), str(tmp_path / "frames.csv")), "paths": paths, "written": written}


def _gather(files) -> study.StudyTable:
    p = files["paths"]
    return study.gather_study(*files["sheets"], p["photo_features"], p["render_features"], p["sidecars"], p["masks"], 1, SEED)


def test_the_study_read_from_the_table_is_the_per_item_files_row_for_row(tmp_path):
    files = _files(tmp_path)
    table_path = tmp_path / "study.npz"
    study.write_study_table(table_path, _gather(files))
    got = load_study(str(table_path), *files["sheets"], 1, SEED, "pairwise_two_view")
    photos, data = got.photos, got.data
    assert list(zip(photos.item_id, photos.frame_id)) == [("a0", "f00"), ("a0", "f01"), ("b0", "f00"), ("b0", "f01")]
    for row, (item, frame, pair) in enumerate(zip(photos.item_id, photos.frame_id, photos.pair_frame)):
        np.testing.assert_array_equal(data.photo_feats[row], files["written"]["photo"][(item, frame)])
        np.testing.assert_array_equal(data.render_feats[data.photo_render[row]], files["written"]["render"][(item, pair)])
        assert photos.V_recon[row] == files["written"]["v_recon"][(item, pair)]
    # The cues are the photo's own, then its item's top and side views, as measured from the masks.
    sheet = pd.read_csv(files["sheets"][1], dtype={"item_id": str, "frame_id": str})
    masks = {(Path(p).parent.name, Path(p).stem): p for p in files["paths"]["masks"]}
    own = references.geom_cues(masks[("b0", "f01")], None, "2,2,12,12", 0.025, None)
    two_view = extents.two_view_cues(sheet, masks)[3]
    np.testing.assert_array_equal(data.geom[3], np.concatenate([own, two_view]))
    assert data.geom.shape[1] == len(study.CUE_NAMES)
    # A single-photo geom method reads only the photo's own cues; the test split only test photos.
    assert load_study(str(table_path), *files["sheets"], 1, SEED, "pairwise_geom").data.geom.shape[1] == len(references.GEOM_CUE_NAMES)
    test_only = load_study(str(table_path), *files["sheets"], 1, SEED, "pairwise", split="test")
    assert set(test_only.photos.item_id) == {"b0"} and test_only.data.geom is None
    np.testing.assert_array_equal(test_only.data.photo_feats[0], files["written"]["photo"][("b0", "f00")])


def test_a_feature_file_of_the_wrong_width_is_named_with_its_item(tmp_path):
    files = _files(tmp_path)
    bad = files["paths"]["photo_features"][1]
    np.save(bad, np.ones((2, DIM + 3), np.float32))
    with pytest.raises(InputError, match=r"photo features in .*b0\.npy are \(2, 7\), expected \(2, 4\)") as err:
        _gather(files)
    assert "b0" in str(err.value)


def test_a_table_gathered_for_other_items_is_refused(tmp_path):
    files = _files(tmp_path)
    table_path = tmp_path / "study.npz"
    (tmp_path / "a").mkdir()
    study.write_study_table(table_path, _gather(_files(tmp_path / "a", {"a0": ITEMS["a0"]})))
    with pytest.raises(InputError, match="has no photo row for this frame") as err:
        load_study(str(table_path), *files["sheets"], 1, SEED, "pairwise")
    assert "b0" in str(err.value) and str(table_path) in str(err.value)


def test_an_unreadable_table_is_named(tmp_path):
    path = tmp_path / "study.npz"
    path.write_bytes(b"not a zip")
    with pytest.raises(InputError, match=f"unreadable study table {path}"):
        study.read_study_table(path)
