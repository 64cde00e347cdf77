"""The finders' own synthfood photos: which items, with which settings, read into one sheet."""

from __future__ import annotations

import json

import pandas as pd
import pytest

from realscale.find.shoot import merged, shoot_frames, shoot_items, with_shoot


def test_shoot_items_take_the_categories_in_turn_under_names_of_their_own():
    items = shoot_items(["apple", "cheese"], 5)
    assert list(items) == ["shoot_apple_00", "shoot_cheese_00", "shoot_apple_01", "shoot_cheese_01", "shoot_apple_02"]
    assert list(items.values()) == ["apple", "cheese", "apple", "cheese", "apple"]
    assert shoot_items([], 0) == {}
    with pytest.raises(ValueError, match="categories"):
        shoot_items([], 3)


def test_the_shoot_changes_only_the_settings_it_names():
    base = {"resolution": 224, "samples": 4, "coins": {"probability": 0.7, "objects": ["coin_eur_1"]}}
    shoot = merged(base, {"resolution": 512, "coins": {"probability": 0.6}, "plate_probability": 0.7})
    assert shoot == {"resolution": 512, "samples": 4, "coins": {"probability": 0.6, "objects": ["coin_eur_1"]}, "plate_probability": 0.7}
    assert base["coins"]["probability"] == 0.7  # the run's own settings are left alone


def test_shoot_photos_join_the_training_sheet(tmp_path):
    meta = tmp_path / "meta.json"
    frame = {"frame_id": "f00", "photo": "p.png", "mask": "m.png", "plate_mask": "pm.png", "ref_object": "card_id1",
             "ref_box": "1,2,30,20", "width": 512}
    meta.write_text(json.dumps({"item_id": "shoot_apple_00", "category": "apple", "frames": [frame, {**frame, "frame_id": "f01", "ref_object": "", "ref_box": ""}]}))
    sheet = shoot_frames([str(meta)])
    assert sheet.frame_id.tolist() == ["f00", "f01"] and set(sheet.category) == {"apple"}
    assert sheet.loc[0, "ref_box"] == "1,2,30,20" and sheet.loc[1, "ref_object"] == ""
    run = pd.DataFrame([{"item_id": "apple_000", "frame_id": "f00", "category": "apple", "photo": "q.png"}])
    both = with_shoot(run, [str(meta)])
    assert both.item_id.tolist() == ["apple_000", "shoot_apple_00", "shoot_apple_00"]
    assert with_shoot(run, []) is run
