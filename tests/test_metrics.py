"""Metrics against hand-computed values (Vinod et al. definitions)."""

from __future__ import annotations

import math

import numpy as np
import pandas as pd
import pytest

from realscale.errors import InputError
from realscale.evaluate import (
    ablation_table,
    energy_metrics,
    kcal_from_volume,
    load_predictions,
    metrics_table,
    size_bucket,
    volume_metrics,
)

GT = [10.0, 20.0, 30.0, 40.0]
EST = [12.0, 18.0, 33.0, 36.0]


def test_volume_metrics_hand_computed():
    m = volume_metrics(EST, GT)
    assert m["n_items"] == 4
    assert m["MAE_ml"] == pytest.approx((2 + 2 + 3 + 4) / 4)
    assert m["MAPE_pct"] == pytest.approx(100 * (0.2 + 0.1 + 0.1 + 0.1) / 4)
    # gt deviations -15,-5,5,15 (SS_tot 500); est deviations -12.75,-6.75,8.25,11.25 (SS 402.75); cross sum 435
    assert m["pearson_r"] == pytest.approx(435 / math.sqrt(500 * 402.75))
    assert m["R2"] == pytest.approx(1 - 33 / 500)  # SS_res = 4+4+9+16
    assert m["cos_sim"] == pytest.approx(2910 / math.sqrt(2853 * 3000))


def test_r2_differs_from_r_squared_for_biased_estimates():
    gt = np.array(GT)
    m = volume_metrics(2 * gt, gt)  # perfectly correlated, but twice too large
    assert m["pearson_r"] == pytest.approx(1.0)
    assert m["cos_sim"] == pytest.approx(1.0)
    assert m["R2"] == pytest.approx(1 - (gt**2).sum() / 500)
    assert m["MAPE_pct"] == pytest.approx(100.0)


def test_degenerate_inputs_give_nan_not_errors():
    one = volume_metrics([5.0], [4.0])
    assert one["n_items"] == 1 and one["MAE_ml"] == pytest.approx(1.0)
    assert math.isnan(one["pearson_r"]) and math.isnan(one["R2"])
    flat = volume_metrics([3.0, 3.0, 3.0], [1.0, 2.0, 3.0])
    assert math.isnan(flat["pearson_r"]) and not math.isnan(flat["R2"])
    empty = volume_metrics([], [])
    assert empty["n_items"] == 0 and math.isnan(empty["MAE_ml"])
    dropped = volume_metrics([np.nan, 12.0, 18.0], [5.0, 10.0, 20.0])
    assert dropped["n_items"] == 2 and dropped["MAE_ml"] == pytest.approx(2.0)
    with pytest.raises(InputError):
        volume_metrics([1.0], [0.0])


@pytest.mark.parametrize(
    "volume, bucket",
    [
        (0.0, "small"),
        (49.999, "small"),
        (50.0, "medium"),
        (300.0, "medium"),
        (300.001, "large"),
        (1e5, "large"),
    ],
)
def test_size_bucket_edges(volume, bucket):
    assert size_bucket(volume) == bucket


def test_size_bucket_rejects_nonsense():
    for bad in (-1.0, float("nan")):
        with pytest.raises(InputError):
            size_bucket(bad)


def test_kcal_conversion_and_energy_metrics():
    assert kcal_from_volume(200.0, 0.5, 3.0) == pytest.approx(300.0)
    assert np.isnan(kcal_from_volume(200.0, 0.5, np.nan))
    np.testing.assert_allclose(kcal_from_volume(np.array([1.0, 2.0]), 2.0, [1.0, 3.0]), [2.0, 12.0])
    e = energy_metrics([110.0, 90.0, np.nan], [100.0, 100.0, 50.0])
    assert e["kcal_MAE"] == pytest.approx(10.0) and e["kcal_MAPE_pct"] == pytest.approx(10.0)


def test_mass_and_kcal_of_an_estimate_use_the_category_density_not_the_items_own():
    # The item weighed 120 g for its 100 mL (density 1.2); the category's density is 1.0. A
    # perfect volume then misses the mass by the density's error, as a user's estimate would.
    items = pd.DataFrame(
        {
            "item_id": ["A", "B"], "category": ["rice", "rice"], "split": ["test", "test"],
            "gt_volume_ml": [100.0, 50.0], "density_g_per_ml": [1.0, 1.0], "kcal_per_g": [2.0, 2.0],
            "gt_mass_g": [120.0, np.nan], "gt_kcal": [240.0, np.nan],
        }
    )
    pred = pd.DataFrame({"item_id": ["A", "B"], "frame_id": ["f0", "f0"], "V_est_ml": [100.0, 55.0], "headline": [True, True]})
    pred["method"], pred["encoder"], pred["recon"] = "pairwise", "enc", "silhouette"
    row = metrics_table(pred, items).iloc[0]
    assert row["MAPE_pct"] == pytest.approx((0 + 10) / 2)
    # A: 100 g against 120 g weighed; B (not weighed): 55 g against 50 mL x 1.0
    assert row["mass_MAPE_pct"] == pytest.approx(100 * (20 / 120 + 5 / 50) / 2)
    assert row["mass_MAE_g"] == pytest.approx((20 + 5) / 2)
    assert row["kcal_MAPE_pct"] == pytest.approx(100 * (40 / 240 + 10 / 100) / 2)


def _items():
    return pd.DataFrame(
        {
            "item_id": ["A", "B", "C"],
            "category": ["rice", "apple", "rice"],
            "split": ["test", "test", "train"],
            "gt_volume_ml": [100.0, 40.0, 70.0],
            "density_g_per_ml": [1.0, 0.5, 1.0],
            "kcal_per_g": [2.0, 4.0, 1.0],
            "gt_kcal": [np.nan, 88.0, np.nan],
        }
    )


def _predictions():
    rows = [
        ("A", "f0", 100.0, True),
        ("A", "f1", 200.0, False),
        ("B", "f0", 48.0, True),
        ("B", "f1", 32.0, False),
        ("C", "f0", 1.0, True),  # a train item: must not count
    ]
    frame = pd.DataFrame(rows, columns=["item_id", "frame_id", "V_est_ml", "headline"])
    frame["method"], frame["encoder"], frame["recon"] = "pairwise", "enc", "silhouette"
    return frame


def test_metrics_table_headline_vs_all_frames():
    headline = metrics_table(_predictions(), _items()).iloc[0]
    assert headline["n_items"] == 2 and headline["protocol"] == "headline"
    assert headline["MAE_ml"] == pytest.approx((0 + 8) / 2)
    assert headline["MAPE_pct"] == pytest.approx((0 + 20) / 2)
    # A: gt kcal from volume 100*1*2 = 200, predicted 200; B: gt_kcal 88 given, predicted 48*0.5*4 = 96
    assert headline["kcal_MAE"] == pytest.approx((0 + 8) / 2)
    assert headline["kcal_MAPE_pct"] == pytest.approx(100 * (0 + 8 / 88) / 2)
    every = metrics_table(_predictions(), _items(), all_frames=True).iloc[0]
    assert every["protocol"] == "all_frames"
    assert every["MAE_ml"] == pytest.approx((50 + 0) / 2)  # A averages to 150, B to 40
    assert every["MAPE_pct"] == pytest.approx((50 + 0) / 2)
    photos = metrics_table(_predictions(), _items(), per_photo=True).iloc[0]
    assert photos["protocol"] == "per_photo" and photos["n_items"] == 4  # the train item's photo is out
    assert photos["MAE_ml"] == pytest.approx((0 + 100 + 8 + 8) / 4)


def test_metrics_table_groups_by_size_and_category():
    by_size = metrics_table(_predictions(), _items(), group_cols=("size_bucket",))
    assert list(by_size["size_bucket"]) == ["small", "medium"]
    assert list(by_size["MAPE_pct"]) == pytest.approx([20.0, 0.0])
    by_cat = metrics_table(_predictions(), _items(), group_cols=["category"]).set_index("category")
    assert by_cat.loc["apple", "MAE_ml"] == pytest.approx(8.0)
    assert set(by_cat.index) == {"apple", "rice"}


def test_metrics_table_flags_upper_bounds_and_duplicate_headlines():
    preds = pd.concat([_predictions(), _predictions().assign(method="plate_prior_true")])
    table = metrics_table(preds, _items()).set_index("method")
    assert bool(table.loc["plate_prior_true", "upper_bound"]) and not bool(
        table.loc["pairwise", "upper_bound"]
    )
    doubled = _predictions().assign(headline=True)
    with pytest.raises(InputError, match="more than one headline"):
        metrics_table(doubled, _items())


def test_load_predictions_checks_columns(tmp_path):
    frame = _predictions().drop(columns=["method", "encoder", "recon"])
    for col in ("category", "v_hat", "v_std", "V_recon", "gt_volume_ml"):
        frame[col] = 1.0
    path = tmp_path / "p.csv"
    frame.to_csv(path, index=False)
    loaded = load_predictions(path, "pairwise", "enc", "silhouette")
    assert loaded["headline"].dtype == bool and set(loaded["method"]) == {"pairwise"}
    frame.drop(columns=["V_est_ml"]).to_csv(path, index=False)
    with pytest.raises(InputError, match="V_est_ml"):
        load_predictions(path, "pairwise")


def test_ablation_table_stacks_settings_in_order():
    t5 = metrics_table(_predictions(), _items())
    t25 = metrics_table(_predictions().assign(V_est_ml=lambda d: d["V_est_ml"] * 1.1), _items())
    tidy = ablation_table({"m=5": t5, "m=25": t25}, "views")
    assert list(tidy["setting"]) == ["m=5", "m=25"] and set(tidy["ablation"]) == {"views"}
    assert tidy.columns[-1] == "kcal_MAPE_pct" and "method" in tidy.columns
    assert tidy.loc[1, "MAE_ml"] != tidy.loc[0, "MAE_ml"]
