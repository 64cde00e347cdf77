"""Blends: a learned method's and a reference baseline's predictions, per photo, in log space."""

from __future__ import annotations

import numpy as np
import pandas as pd
import pytest

from realscale.blend import blend_cv, blend_method, blend_predictions
from realscale.errors import InputError
from realscale.evaluate import PREDICTION_COLUMNS, cv_summary, cv_table, write_predictions


def _table(rows, v_est, v_recon=2.0):
    """A predictions table over (item, frame) rows; the first frame of each item is the headline."""
    items, frames = zip(*rows)
    return pd.DataFrame(
        {
            "item_id": list(items),
            "frame_id": list(frames),
            "category": "apple",
            "v_hat": np.asarray(v_est, float) / v_recon,
            "v_std": 0.1,
            "V_recon": v_recon,
            "V_est_ml": np.asarray(v_est, float),
            "gt_volume_ml": 100.0,
            "headline": [frame == "f00" for frame in frames],
        }
    )


def test_photos_with_a_reference_get_the_geometric_mean_and_the_others_keep_the_learned_volume():
    learned = _table([("a", "f00"), ("a", "f01"), ("b", "f00")], [50.0, 80.0, 120.0])
    # the baseline predicts only the photos that show a coin, in another order
    reference = _table([("b", "f00"), ("a", "f00")], [30.0, 200.0])
    out = blend_predictions(learned, reference)
    assert out.V_est_ml.tolist() == pytest.approx([100.0, 80.0, 60.0])  # sqrt(50*200), kept, sqrt(120*30)
    assert out.blended.tolist() == [True, False, True]
    assert out.V_learned_ml.tolist() == [50.0, 80.0, 120.0]
    assert out.V_reference_ml.iloc[0] == 200.0 and np.isnan(out.V_reference_ml.iloc[1])
    assert np.allclose(out.v_hat * out.V_recon, out.V_est_ml)
    assert out[["item_id", "frame_id", "headline"]].equals(learned[["item_id", "frame_id", "headline"]])


def test_the_weight_moves_the_blend_between_its_parts():
    learned = _table([("a", "f00")], [10.0])
    reference = _table([("a", "f00")], [1000.0])
    assert blend_predictions(learned, reference, weight=1.0).V_est_ml.iloc[0] == pytest.approx(10.0)
    assert blend_predictions(learned, reference, weight=0.0).V_est_ml.iloc[0] == pytest.approx(1000.0)
    assert blend_predictions(learned, reference, weight=0.25).V_est_ml.iloc[0] == pytest.approx(10 ** 2.5)
    with pytest.raises(InputError, match="weight"):
        blend_predictions(learned, reference, weight=1.5)


def test_a_reference_that_predicts_a_photo_twice_is_refused():
    learned = _table([("a", "f00")], [10.0])
    reference = _table([("a", "f00"), ("a", "f00")], [20.0, 30.0])
    with pytest.raises(InputError, match="a/f00 twice"):
        blend_predictions(learned, reference)


def test_blend_method_writes_a_predictions_table_from_its_parts_files(tmp_path):
    learned, reference, out = tmp_path / "pairwise_geom.csv", tmp_path / "coin_prior.csv", tmp_path / "blend.csv"
    write_predictions(learned, _table([("a", "f00"), ("b", "f00")], [50.0, 70.0]))
    write_predictions(reference, _table([("a", "f00")], [200.0]))
    lines = []
    blend_method("pairwise_geom_coin", str(learned), str(reference), str(out), log=lines.append)
    table = pd.read_csv(out)
    assert list(table.columns[: len(PREDICTION_COLUMNS)]) == list(PREDICTION_COLUMNS)
    assert table.V_est_ml.tolist() == pytest.approx([100.0, 70.0])
    assert "1 of 2 test photos blended with coin_prior" in lines[0]
    with pytest.raises(InputError, match="unknown blend"):
        blend_method("pairwise_coin", str(learned), str(reference), str(tmp_path / "x.csv"))


def test_every_blend_joins_a_learned_method_and_a_baseline_that_the_config_offers():
    """A blend whose part is misspelt, or that the schema does not accept, could never run."""
    from pathlib import Path

    import yaml

    from realscale.methods import BASELINE_METHODS, BLEND_METHODS, LEARNED_METHODS

    schema = yaml.safe_load((Path(__file__).resolve().parents[1] / "config/schema.yaml").read_text())
    offered = set(schema["properties"]["evaluate"]["properties"]["methods"]["items"]["enum"])
    assert "pairwise_two_view_coin" in BLEND_METHODS
    for name, (learned, reference) in BLEND_METHODS.items():
        assert learned in LEARNED_METHODS and reference in BASELINE_METHODS, name
        assert {name, learned, reference} <= offered, name


def test_a_blends_cv_needs_its_parts_held_out_in_the_same_folds():
    learned = _table([("a", "f00"), ("a", "f01"), ("b", "f00")], [50.0, 80.0, 120.0]).assign(fold=[0, 0, 1])
    reference = _table([("b", "f00"), ("a", "f00")], [30.0, 200.0]).assign(fold=[1, 0])
    out = blend_cv("pairwise_two_view_coin", learned, reference)
    assert out.V_est_ml.tolist() == pytest.approx([100.0, 80.0, 60.0])  # as the blend itself: a/f01 has no coin
    assert out.fold.tolist() == [0, 0, 1] and out.blended.tolist() == [True, False, True]
    with pytest.raises(InputError, match="different folds.*train.seed"):
        blend_cv("pairwise_two_view_coin", learned, reference.assign(fold=[0, 1]))


def test_the_cv_table_puts_every_methods_cv_figures_side_by_side_best_first():
    good = _table([("a", "f00"), ("b", "f00")], [100.0, 90.0]).assign(fold=[0, 1])  # 0 and 10% off
    poor = _table([("a", "f00"), ("b", "f00")], [150.0, 100.0]).assign(fold=[0, 1])  # 50 and 0% off
    table = cv_table([cv_summary(poor, "coin_ridge", {}, 2), cv_summary(good, "pairwise_two_view", {}, 2)])
    assert table.method.tolist() == ["pairwise_two_view", "coin_ridge"]
    assert table.MAPE_pct_per_photo.tolist() == pytest.approx([5.0, 25.0])
    assert table.loc[1, ["fold_MAPE_pct_min", "fold_MAPE_pct_max"]].tolist() == pytest.approx([0.0, 50.0])
    assert table.loc[0, ["folds", "photos", "items"]].tolist() == [2, 2, 2]
