"""Tests of the small-data training controls (validation items, early stopping, feature noise)
and of the prior-relative method ``pairwise_prior``."""

from __future__ import annotations

import json
from dataclasses import replace
import math

import numpy as np
import pandas as pd
import pytest
import torch

from realscale.cross_validate import cross_validate
from realscale.errors import ConfigError, InputError
from realscale.evaluate import cv_summary
from realscale.folds import proportional_counts, split_validation, stratified_folds
from realscale.optim import Adam, EarlyStopping
from realscale.predict import predict_method
from realscale.priors import ANY_FOOD, PRIOR_FOLDS, reference_metric_ml, reference_priors, training_priors
from realscale.references import GEOM_CUE_NAMES
from realscale.scale_model import CategoryPriors, PairData, ReferencePriors, load_model, predict_scale, priors_from_dict, save_model
from realscale.method_study import Study
from realscale.train import TrainConfig, train_method, train_scale_model, training_summary

FAST = dict(epochs=30, lr=3e-3, hidden=(32, 16), step_size=10, gamma=0.7, device="cpu")
QUIET = lambda message: None  # noqa: E731


def photo_sheet(items_per_category: dict[str, int], photos_per_item: int = 4, seed: int = 0) -> pd.DataFrame:
    """One row per photo (item_id, category), rows shuffled so nothing relies on their order."""
    rows = [
        {"item_id": f"{cat}_{i:02d}", "frame_id": f"f{k:02d}", "category": cat}
        for cat, n in items_per_category.items()
        for i in range(n)
        for k in range(photos_per_item)
    ]
    table = pd.DataFrame(rows)
    return table.iloc[np.random.default_rng(seed).permutation(len(table))].reset_index(drop=True)


# --------------------------------------------------------------------------- validation items


def test_split_validation_is_itemwise_stratified_and_deterministic():
    photos = photo_sheet({"apple": 10, "bread": 4, "egg": 1})
    train, val = split_validation(photos, 0.25, seed=0)
    assert sorted(np.concatenate([train, val]).tolist()) == list(range(len(photos)))
    val_items = set(photos.item_id.iloc[val])
    # All four photos of an item are on one side.
    assert not val_items & set(photos.item_id.iloc[train])
    assert len(val) == 4 * len(val_items)
    # round(0.25 x 15) = 4 items: apple 2.5 -> 3 (largest remainder), bread 1, egg (one item) none.
    per_category = pd.Series(sorted(val_items)).str.split("_").str[0].value_counts().to_dict()
    assert per_category == {"apple": 3, "bread": 1}
    assert set(photos.category.iloc[train]) == {"apple", "bread", "egg"}  # each keeps a train item
    # Same seed -> same items, whatever the row order; another seed -> other items.
    again = photo_sheet({"apple": 10, "bread": 4, "egg": 1}, seed=5)
    assert set(again.item_id.iloc[split_validation(again, 0.25, seed=0)[1]]) == val_items
    assert set(photos.item_id.iloc[split_validation(photos, 0.25, seed=1)[1]]) != val_items


def test_proportional_counts_share_by_largest_remainder_and_keep_an_item_in():
    sizes = {"a": 10, "b": 5, "c": 1, "d": 2}
    # quotas of 6: a 3.33, b 1.67, c 0.33, d 0.67: floors, then the two largest remainders
    assert proportional_counts(sizes, 6, seed=0, at_least_one=False) == {"a": 3, "b": 2, "c": 0, "d": 1}
    # at_least_one: every category of two or more items first gets one, a lone item never goes
    assert proportional_counts(sizes, 3, seed=0, at_least_one=True) == {"a": 1, "b": 1, "c": 0, "d": 1}
    # no category is emptied, even where that leaves the total short
    assert proportional_counts({"a": 2, "b": 1}, 3, seed=0, at_least_one=False) == {"a": 1, "b": 0}


def test_split_validation_keeps_a_train_item_per_category_and_checks_fraction():
    photos = photo_sheet({"apple": 2, "bread": 3}, photos_per_item=2)
    train, val = split_validation(photos, 0.9, seed=0)
    assert set(photos.category.iloc[train]) == {"apple", "bread"}
    assert photos.item_id.iloc[val].nunique() == 3  # 1 of 2 apples, 2 of 3 breads
    train, val = split_validation(photos, 0.0, seed=0)
    assert len(val) == 0 and len(train) == len(photos)
    with pytest.raises(ConfigError, match="val_fraction"):
        split_validation(photos, 1.0, seed=0)
    with pytest.raises(ConfigError, match="val_fraction"):
        TrainConfig(val_fraction=-0.1).validate()
    with pytest.raises(ConfigError, match="patience"):
        TrainConfig(patience=-1).validate()


# --------------------------------------------------------------------------- early stopping


def test_early_stopping_counts_epochs_since_a_strict_improvement():
    stopper = EarlyStopping(patience=3)
    stopped = None
    for epoch, loss in enumerate([1.0, 0.8, 0.9, 0.8, 0.85, 0.7], start=1):
        stopper.update(epoch, loss)
        if stopper.should_stop(epoch):
            stopped = epoch
            break
    # 0.8 again at epoch 4 is no improvement, so epochs 3-5 are the three without one.
    assert (stopper.best_epoch, stopper.best_loss, stopped) == (2, 0.8, 5)
    never = EarlyStopping(patience=0)
    for epoch, loss in enumerate([1.0, 2.0, 3.0, 4.0], start=1):
        never.update(epoch, loss)
        assert not never.should_stop(epoch)
    assert not EarlyStopping(patience=1).update(1, math.nan)


def overshoot_case(seed: int = 0) -> tuple[PairData, np.ndarray, np.ndarray]:
    """Train: feature 0 < 0 -> v = 1, else v = 16. Validation: feature 0 < 0 but v = 2.

    The prediction for the first group starts near the middle of the log bounds (about 4),
    passes 2 on its way down to 1, so the validation loss falls, then rises.
    """
    rng = np.random.default_rng(seed)
    n, dim = 200, 4
    photo = rng.normal(size=(n, dim)).astype(np.float32)
    target = np.where(photo[:, 0] > 0, 16.0, 1.0).astype(np.float32)
    train = np.arange(160)
    val = np.arange(160, n)[photo[160:, 0] <= 0]
    target[val] = 2.0
    data = PairData(photo, rng.normal(size=(n, 2, dim)).astype(np.float32), np.arange(n), target)
    return data, train, val


def val_mape(model, data: PairData, val: np.ndarray) -> float:
    v_hat, _ = predict_scale(model, data, val)
    return float(np.mean(np.abs(data.target[val] - v_hat) / data.target[val]))


def test_training_stops_after_patience_and_restores_the_best_weights():
    data, train, val = overshoot_case()
    patience = 3
    cfg = TrainConfig(**{**FAST, "epochs": 40, "patience": patience})
    model, history = train_scale_model(data, train, "pairwise", cfg, log=QUIET, val_idx=val)
    losses = [row["val_loss"] for row in history]
    best = int(np.argmin(losses)) + 1
    assert best > 1  # the constructed case improves first ...
    assert all(np.diff(losses[:best]) < 0) and all(np.diff(losses[best - 1 :]) > 0)  # ... then worsens
    assert len(history) == best + patience < cfg.epochs
    assert [row["epoch"] for row in history] == list(range(1, best + patience + 1))
    info = model.info
    assert (info["best_epoch"], info["stopped_epoch"], info["restored_best"]) == (best, best + patience, True)
    assert info["best_val_loss"] == min(losses)
    assert val_mape(model, data, val) == pytest.approx(min(losses), rel=1e-12)  # the best epoch's weights
    last, last_history = train_scale_model(
        data, train, "pairwise", TrainConfig(**{**cfg.__dict__, "restore_best": False}), log=QUIET, val_idx=val
    )
    assert val_mape(last, data, val) == pytest.approx(last_history[-1]["val_loss"], rel=1e-12)
    assert last_history[-1]["val_loss"] > min(losses)


def test_without_validation_patience_never_stops():
    data, train, _ = overshoot_case()
    lines: list[str] = []
    cfg = TrainConfig(**{**FAST, "epochs": 8, "patience": 2})
    model, history = train_scale_model(data, train, "pairwise", cfg, log=lines.append)
    assert len(history) == 8 and all(math.isnan(row["val_loss"]) for row in history)
    assert (model.info["best_epoch"], model.info["best_val_loss"], model.info["stopped_epoch"]) == (None, None, 8)
    assert any("patience 2 ignored" in line for line in lines)


# --------------------------------------------------------------------------- feature noise


def test_feature_noise_zero_is_todays_training_and_noise_is_seeded():
    data, train, val = overshoot_case()
    base = dict(FAST, epochs=4, dropout=0.1)
    today, _ = train_scale_model(data, train, "pairwise", TrainConfig(**base), log=QUIET)
    explicit, _ = train_scale_model(
        data, train, "pairwise",
        TrainConfig(**base, feature_noise=0.0, val_fraction=0.0, patience=0, restore_best=True), log=QUIET,
    )
    np.testing.assert_array_equal(predict_scale(today, data, val)[0], predict_scale(explicit, data, val)[0])
    noisy = [
        train_scale_model(data, train, "pairwise", TrainConfig(**base, feature_noise=0.5), log=QUIET)[0]
        for _ in range(2)
    ]
    first, second = (predict_scale(m, data, val)[0] for m in noisy)
    np.testing.assert_array_equal(first, second)  # seeded: the same noise each run
    assert not np.array_equal(first, predict_scale(today, data, val)[0])  # and it is applied
    np.testing.assert_array_equal(first, predict_scale(noisy[0], data, val)[0])  # never at prediction


# --------------------------------------------------------------------------- pairwise_prior

PRIORS_ML = {"apple": 180.0, "bread": 60.0, "cake": 320.0, "egg": 50.0}


def prior_study(seed: int = 0, n_items: int = 40, photos_per_item: int = 3) -> Study:
    """Items whose volume is their category's prior times a factor set by the first geometric cue.

    The photo and render features carry no information, so only the prior and the cue can
    explain a volume; reconstructions have arbitrary V_recon.
    """
    rng = np.random.default_rng(seed)
    rows, cues = [], []
    for cat, prior in PRIORS_ML.items():
        for i in range(n_items):
            cue = rng.uniform(-1.0, 1.0)
            volume = prior * math.exp(0.3 * cue)
            split = "test" if i >= 30 else "train"
            for k in range(photos_per_item):
                rows.append(
                    {"item_id": f"{cat}_{i:02d}", "frame_id": f"f{k:02d}", "category": cat, "split": split,
                     "headline": k == 0, "pair_frame": "f00", "V_recon": rng.uniform(0.5, 2.0),
                     "gt_volume_ml": volume}
                )
                cues.append([cue + 0.01 * rng.normal(), rng.uniform(), rng.uniform()])
    photos = pd.DataFrame(rows)
    n, views, dim = len(photos), 2, 8
    priors = training_priors(photos)
    data = PairData(
        photo_feats=rng.normal(size=(n, dim)).astype(np.float32),
        render_feats=rng.normal(size=(n, views, dim)).astype(np.float32),
        photo_render=np.arange(n),
        target=(photos.gt_volume_ml / priors.lookup(photos.category)).to_numpy(dtype=np.float32),
        geom=np.array(cues, dtype=np.float32),
    )
    return Study(photos=photos, data=data, priors=priors)


def test_training_priors_are_train_item_geometric_means():
    photos = pd.DataFrame(
        {"item_id": ["a1", "a1", "a2", "b1", "t1"], "category": ["apple", "apple", "apple", "bread", "apple"],
         "split": ["train", "train", "train", "train", "test"], "gt_volume_ml": [100.0, 100.0, 400.0, 50.0, 1e6]}
    )
    priors = training_priors(photos)
    # One volume per item (a1's two photos count once); the test item's volume is never used.
    assert priors.by_category == pytest.approx({"apple": 200.0, "bread": 50.0})
    assert priors.fallback == pytest.approx((100.0 * 400.0 * 50.0) ** (1 / 3))
    np.testing.assert_allclose(priors.lookup(["bread", "kiwi"]), [50.0, priors.fallback])
    assert training_priors(photos[photos.split == "test"]) is None
    assert CategoryPriors.from_dict(priors.to_dict()) == priors


def test_pairwise_prior_learns_the_cue_factor_and_predicts_with_its_training_priors(tmp_path):
    study = prior_study()
    paths = {k: str(tmp_path / f"{k}") for k in ("model.pt", "card.json", "train.csv")}
    train_cfg = dict(FAST, epochs=40, val_fraction=0.2, patience=8)
    train_method(study, "pairwise_prior", train_cfg, 1, paths["model.pt"], paths["card.json"],
                 paths["train.csv"], card_extra={}, log=QUIET)
    card = json.loads(open(paths["card.json"]).read())
    assert card["info"]["n_val_photos"] == 0.2 * 30 * 4 * 3  # 6 of 30 train items per category, 3 photos each
    assert 1 <= card["info"]["best_epoch"] <= card["info"]["stopped_epoch"] <= 40
    assert pd.read_csv(paths["train.csv"]).val_loss.notna().all()
    stored = load_model(paths["model.pt"]).priors
    assert stored == study.priors

    views = np.arange(study.data.n_views)
    predictions = predict_method(study, paths["model.pt"], views, str(tmp_path / "pred.csv"), log=QUIET)
    test = study.photos[study.photos.split == "test"]
    np.testing.assert_allclose(predictions.V_prior, stored.lookup(test.category))
    np.testing.assert_allclose(predictions.V_est_ml, predictions.v_hat * predictions.V_prior)
    np.testing.assert_allclose(predictions.V_recon, test.V_recon)  # the reconstruction's, kept as is
    ape = np.abs(predictions.V_est_ml - predictions.gt_volume_ml) / predictions.gt_volume_ml
    prior_ape = np.abs(predictions.V_prior - predictions.gt_volume_ml) / predictions.gt_volume_ml
    assert ape.mean() < 0.05 and ape.mean() < prior_ape.mean() / 2  # the cue factor was learned

    # A test-only study whose gt volumes are wrong and which has no priors of its own: the
    # predictions come from the model's stored training priors, so they do not move.
    is_test = study.photos.split == "test"
    photos = study.photos.assign(gt_volume_ml=np.where(is_test, 7.0, study.photos.gt_volume_ml))
    no_targets = np.full(study.data.n_photos, np.nan, dtype=np.float32)
    data = PairData(study.data.photo_feats, study.data.render_feats, study.data.photo_render, no_targets, study.data.geom)
    moved = predict_method(Study(photos, data), paths["model.pt"], views, str(tmp_path / "p2.csv"), log=QUIET)
    np.testing.assert_array_equal(moved.V_est_ml, predictions.V_est_ml)
    assert (moved.gt_volume_ml == 7.0).all()


def test_cv_folds_spread_each_category_and_balance_the_fold_sizes():
    sizes = {"apple": 14, "banana": 10, "kiwi": 5, "bun": 3, "pear": 2, "lemon": 1, "grape": 1}
    items = [f"{cat}{i:03d}" for cat, n in sizes.items() for i in range(n)]
    categories = [item[:-3] for item in items]
    folds = stratified_folds(items, categories, 5, seed=0)
    assert sorted(folds) == sorted(items) and set(folds.values()) == set(range(5))
    counts = pd.Series(folds).value_counts()
    assert counts.max() - counts.min() <= 1
    spread = pd.Series(folds).groupby(pd.Series(categories, index=items)).nunique()
    assert spread.to_dict() == {cat: min(n, 5) for cat, n in sizes.items()}
    # Seeded and independent of the sheet's order; another seed deals the items otherwise.
    assert stratified_folds(items[::-1], categories[::-1], 5, seed=0) == folds
    assert stratified_folds(items, categories, 5, seed=1) != folds
    # One row per photo deals the same folds; an item under two categories is refused.
    assert stratified_folds(items + items[:7], categories + categories[:7], 5, seed=0) == folds
    with pytest.raises(InputError, match="'apple000' has photos in more than one category"):
        stratified_folds(items + ["apple000"], categories + ["pear"], 5, seed=0)


def test_cross_validation_holds_out_whole_training_items_and_never_reads_the_test_split():
    study = prior_study(n_items=34)  # items 0-29 of each category train, 30-33 test
    settings = dict(FAST, epochs=40)
    views = np.arange(study.data.n_views)
    out = cross_validate(study, "pairwise_prior", settings, 1, 4, views, log=QUIET)
    train = study.photos[study.photos.split == "train"]
    # Every training photo is predicted once, from the fold that held its item out; no test photo.
    assert sorted(zip(out.item_id, out.frame_id)) == sorted(zip(train.item_id, train.frame_id))
    assert (out.groupby("item_id").fold.nunique() == 1).all()
    assert sorted(out.groupby("fold").item_id.nunique()) == [30, 30, 30, 30]
    assert (out.groupby("category").fold.nunique() == 4).all()  # no fold holds out a whole category
    ape = np.abs(out.V_est_ml - out.gt_volume_ml) / out.gt_volume_ml
    assert ape.mean() < 0.1  # the cue factor is learned without the held-out items

    # The test split's volumes and features are never read: scrambling them changes nothing.
    is_test = (study.photos.split == "test").to_numpy()
    rng = np.random.default_rng(5)
    photos = study.photos.assign(gt_volume_ml=np.where(is_test, 1e4, study.photos.gt_volume_ml))
    feats = study.data.photo_feats.copy()
    feats[is_test] = rng.normal(size=feats[is_test].shape) * 100
    target = np.where(is_test, np.nan, study.data.target).astype(np.float32)
    scrambled = Study(photos, replace(study.data, photo_feats=feats, target=target), study.priors)
    again = cross_validate(scrambled, "pairwise_prior", settings, 1, 4, views, log=QUIET)
    np.testing.assert_allclose(again.V_est_ml, out.V_est_ml, rtol=1e-5)

    summary = cv_summary(out, "pairwise_prior", settings, 4)
    assert summary["per_photo"]["n"] == len(train) and summary["per_item"]["n"] == train.item_id.nunique()
    assert summary["per_photo"]["MAPE_pct"] == pytest.approx(100 * ape.mean())
    assert len(summary["per_fold_MAPE_pct"]) == 4
    with pytest.raises(ConfigError, match="folds"):
        cross_validate(study, "pairwise_prior", settings, 1, 1, views, log=QUIET)


def test_train_cues_switch_off_the_cues_left_out_for_training_and_prediction(tmp_path):
    # prior_study's volume follows its first cue; placed as log_food_area_m2 in a full cue table.
    study = prior_study(n_items=34, photos_per_item=1)
    informative = GEOM_CUE_NAMES.index("log_food_area_m2")
    rng = np.random.default_rng(1)
    geom = rng.uniform(size=(study.data.n_photos, len(GEOM_CUE_NAMES))).astype(np.float32)
    geom[:, informative] = study.data.geom[:, 0]
    study = Study(study.photos, replace(study.data, geom=geom), study.priors)
    test = study.photos.split == "test"
    views = np.arange(study.data.n_views)
    ape = {}
    for name, cues in (("with", ["log_food_area_m2", "has_ref"]), ("without", ["food_area_frac", "has_ref"])):
        paths = {k: str(tmp_path / f"{name}_{k}") for k in ("model.pt", "card.json", "train.csv")}
        train_method(study, "pairwise_prior", dict(FAST, epochs=40, cues=cues), 1, paths["model.pt"],
                     paths["card.json"], paths["train.csv"], card_extra={}, log=QUIET)
        pred = predict_method(study, paths["model.pt"], views, str(tmp_path / f"{name}.csv"), log=QUIET)
        ape[name] = float((np.abs(pred.V_est_ml - pred.gt_volume_ml) / pred.gt_volume_ml).mean())
        # A cue left out cannot move a prediction, whatever its value at prediction time.
        moved = geom.copy()
        moved[:, [i for i, cue in enumerate(GEOM_CUE_NAMES) if cue not in cues]] *= 50.0
        again = predict_method(Study(study.photos, replace(study.data, geom=moved)), paths["model.pt"], views,
                               str(tmp_path / f"{name}_moved.csv"), log=QUIET)
        np.testing.assert_allclose(again.V_est_ml, pred.V_est_ml, rtol=1e-5)
    assert ape["with"] < 0.5 * ape["without"]  # the informative cue was used only when kept
    assert len(test[test]) == len(pred)

    with pytest.raises(ConfigError, match="food_size_in_bananas"):
        train_method(study, "pairwise_prior", dict(FAST, cues=["food_size_in_bananas"]), 1, *paths.values(),
                     card_extra={}, log=QUIET)


def test_pairwise_prior_needs_priors_and_geom_and_saves_them(tmp_path):
    study = prior_study(n_items=32, photos_per_item=1)
    train = np.flatnonzero(study.photos.split == "train")
    cfg = TrainConfig(**{**FAST, "epochs": 2})
    with pytest.raises(InputError, match="priors"):
        train_scale_model(study.data, train, "pairwise_prior", cfg, log=QUIET)
    no_cues = PairData(study.data.photo_feats, study.data.render_feats, study.data.photo_render, study.data.target)
    with pytest.raises(InputError, match="geom"):
        train_scale_model(no_cues, train, "pairwise_prior", cfg, log=QUIET, priors=study.priors)
    model, _ = train_scale_model(study.data, train, "pairwise_prior", cfg, log=QUIET, priors=study.priors)
    assert model.info["category_priors_ml"] == study.priors.by_category
    save_model(model, tmp_path / "prior.pt")
    loaded = load_model(tmp_path / "prior.pt")
    assert loaded.priors == study.priors and loaded.geom_dim == 3
    np.testing.assert_array_equal(
        predict_scale(loaded, study.data, train)[0], predict_scale(model, study.data, train)[0]
    )


@pytest.mark.parametrize("weight_decay", [0.0, 1e-3])
def test_own_adam_and_step_schedule_match_torch_optim_bit_for_bit(weight_decay):
    def run(make):
        torch.manual_seed(0)
        net = torch.nn.Sequential(torch.nn.Linear(6, 8), torch.nn.ReLU(), torch.nn.Linear(8, 1))
        step, end_epoch, lr = make(net)
        data = torch.randn(40, 6, generator=torch.Generator().manual_seed(1))
        lrs = []
        for _ in range(7):
            for batch in data.split(16):
                loss = net(batch).abs().mean()
                loss.backward()
                step()
            lrs.append(lr())
            end_epoch()
        return [p.detach().clone() for p in net.parameters()], lrs

    def ours(net):
        opt = Adam(net.parameters(), lr=1e-2, weight_decay=weight_decay, step_size=3, gamma=0.7)

        def step():
            opt.step()
            opt.zero_grad()

        return step, opt.end_epoch, lambda: opt.lr

    def theirs(net):
        opt = torch.optim.Adam(net.parameters(), lr=1e-2, weight_decay=weight_decay, fused=True)
        sched = torch.optim.lr_scheduler.StepLR(opt, step_size=3, gamma=0.7)

        def step():
            opt.step()
            opt.zero_grad(set_to_none=True)

        return step, sched.step, lambda: opt.param_groups[0]["lr"]

    mine, my_lrs = run(ours)
    ref, ref_lrs = run(theirs)
    assert my_lrs == ref_lrs
    for a, b in zip(mine, ref):
        assert torch.equal(a, b)


def test_training_summary_says_what_the_photos_were():
    photos = pd.DataFrame(
        {
            "item_id": ["a1", "a1", "b1", "e1"],
            "category": ["apple", "apple", "bagel", "egg"],
            "photo": ["data/synthfood/a1/photos/f00.png", "data/synthfood/a1/photos/f01.png",
                      "data/synthfood/b1/photos/f00.png", "data/ecustfd/e1/photos/f00.png"],
            "view": ["top", "side", "", "top"],
            "ref_object": ["coin_cny_1yuan", "", "", "coin_eur_1"],
        }
    )
    summary = training_summary(photos)
    assert summary == {
        "datasets": ["ecustfd", "synthfood"],
        "items": 3,
        "photos": 4,
        "categories": ["apple", "bagel", "egg"],
        "views": {"side": 1, "top": 2, "unrecorded": 1},
        "share_with_reference_object": 0.5,
        "reference_objects": ["coin_cny_1yuan", "coin_eur_1"],
    }


def test_reference_priors_correct_the_coin_scaled_area_per_category_and_view():
    # apple top photos: V = 2 x area^1.5; side photos: V = 4 x; bread has top photos only.
    priors = ReferencePriors.from_photos(
        categories=["apple", "apple", "apple", "bread", "bread"],
        views=["top", "top", "side", "top", "top"],
        metric_ml=[100.0, 50.0, 100.0, 10.0, np.nan],
        gt_ml=[200.0, 100.0, 400.0, 30.0, 45.0],
        items=["a1", "a2", "a3", "b1", "b2"],
    )
    assert priors.by_category_view == pytest.approx({"apple|top": math.log(2.0), "apple|side": math.log(4.0),
                                                     "bread|top": math.log(3.0)})
    assert priors.by_category["apple"] == pytest.approx((2 * math.log(2.0) + math.log(4.0)) / 3)
    v = priors.lookup(["apple", "bread", "bread", "kiwi"], ["side", "side", "top", "top"], [10.0, 20.0, np.nan, 5.0])
    # apple side x4; bread has no side photo: all foods' side correction (x4) times bread's own
    # offset from all foods' top photos (x3 against their 12^(1/3)); no coin: the category prior;
    # kiwi was never seen: the correction over all top photos (apple's two x2, bread's x3).
    assert v[0] == pytest.approx(40.0)
    assert v[1] == pytest.approx(20.0 * 4.0 * 3.0 / 12.0 ** (1 / 3))
    assert v[2] == pytest.approx(math.sqrt(30.0 * 45.0))
    assert v[3] == pytest.approx(5.0 * (2.0 * 2.0 * 3.0) ** (1 / 3))
    assert priors.by_view == pytest.approx({"top": math.log(12.0) / 3, "side": math.log(4.0)})
    # apple's photos lie on their views' corrections on average; bread's above all foods' top
    assert priors.category_offset == pytest.approx({"apple": (2 * math.log(2.0) - 2 * math.log(12.0) / 3) / 3,
                                                    "bread": math.log(3.0) - math.log(12.0) / 3})
    assert priors_from_dict(priors.to_dict()) == priors
    assert priors_from_dict(priors.categories.to_dict()) == priors.categories
    # a fit saved before the offsets takes the category's mean over all views for a missing view
    old = {k: v for k, v in priors.to_dict().items() if k not in ("category_offset", "family_offset")}
    assert priors_from_dict(old).lookup(["bread"], ["side"], [20.0])[0] == pytest.approx(60.0)



def test_an_unseen_category_takes_its_shape_family_correction():
    # bread_slice top photos: V = 0.25 x area^1.5, side photos 2 x; apple 2 x on every view.
    # "bread" (made by the bread_slice generator) and "grape" (no generator) were never seen.
    family_of = {"apple": "apple", "bread_slice": "bread_slice", "bread": "bread_slice", "peach": "apple"}
    priors = ReferencePriors.from_photos(
        categories=["bread_slice", "bread_slice", "apple", "apple"],
        views=["top", "side", "top", "side"],
        metric_ml=[100.0, 100.0, 100.0, 100.0],
        gt_ml=[25.0, 200.0, 200.0, 200.0],
        items=["s1", "s2", "a1", "a2"],
        family_of=family_of,
    )
    v = priors.lookup(["bread", "bread", "bread", "grape", "bread_slice"], ["top", "side", "", "top", "top"],
                      [10.0] * 5)
    assert v[0] == pytest.approx(2.5)  # the family's top-view correction
    assert v[1] == pytest.approx(20.0)
    assert v[2] == pytest.approx(10.0 * math.sqrt(0.25 * 2.0))  # an unknown view: the family's mean
    assert v[3] == pytest.approx(10.0 * math.sqrt(0.25 * 2.0))  # no family: all foods' top photos
    assert priors.lookup(["grape", ANY_FOOD], ["", "side"], [10.0, 10.0]) == pytest.approx(
        [10.0 * math.exp(priors.overall), 20.0])  # and of no view, all photos; no food in particular, all foods
    assert v[4] == pytest.approx(2.5)  # a seen category keeps its own
    assert [priors.correction_source(c) for c in ("bread_slice", "bread", "grape")] == [
        "category", "family bread_slice", "overall"]
    assert priors_from_dict(priors.to_dict()) == priors
    # A fit saved before shape families loads, and its unseen categories take the overall correction.
    old = {k: v for k, v in priors.to_dict().items() if k not in ("by_family_view", "by_family", "family_of", "by_view")}
    assert priors_from_dict(old).lookup(["bread"], ["top"], [10.0])[0] == pytest.approx(10.0 * math.exp(priors.overall))

def ref_study(n_items: int = 40, seed: int = 0) -> Study:
    """A coin-scaled area sets each volume (x a per-category factor), and a second cue the rest."""
    rng = np.random.default_rng(seed)
    rows, geom = [], []
    for cat, factor in (("apple", 2.0), ("bread", 0.5)):
        for i in range(n_items):
            log_area = rng.uniform(-6.0, -5.0)  # 25 to 67 cm^2
            extra = rng.uniform(-1.0, 1.0)
            volume = factor * math.exp(1.5 * log_area) * 1e6 * math.exp(0.4 * extra)
            cues = dict.fromkeys(GEOM_CUE_NAMES, 0.0)
            cues.update(has_ref=1.0, log_food_area_m2=log_area, food_area_frac=extra)
            rows.append({"item_id": f"{cat}_{i:02d}", "frame_id": "f00", "category": cat, "view": "top",
                         "split": "test" if i >= 30 else "train", "headline": True, "pair_frame": "f00",
                         "V_recon": 1.0, "gt_volume_ml": volume})
            geom.append([cues[name] for name in GEOM_CUE_NAMES])
    photos = pd.DataFrame(rows)
    geom = np.array(geom, dtype=np.float32)
    priors, prior_ml = reference_priors(photos, reference_metric_ml(geom), seed=0)
    n = len(photos)
    data = PairData(
        photo_feats=rng.normal(size=(n, 8)).astype(np.float32),
        render_feats=rng.normal(size=(n, 2, 8)).astype(np.float32),
        photo_render=np.arange(n),
        target=(photos.gt_volume_ml / prior_ml).to_numpy(dtype=np.float32),
        geom=geom,
    )
    return Study(photos=photos, data=data, priors=priors, prior_ml=prior_ml)


def test_pairwise_ref_trains_on_out_of_fold_priors_and_predicts_with_the_saved_fit(tmp_path):
    study = ref_study()
    photos, train = study.photos, (study.photos.split == "train").to_numpy()
    full = study.priors.lookup(photos.category, photos.view, reference_metric_ml(study.data.geom))
    # Test photos get the full fit; a training photo's prior comes from the other folds only.
    np.testing.assert_allclose(study.prior_ml[~train], full[~train])
    assert not np.allclose(study.prior_ml[train], full[train])
    one_fold = photos.item_id.iloc[0]
    held = (photos.item_id == one_fold).to_numpy()
    assert PRIOR_FOLDS == 5 and np.isfinite(study.prior_ml).all()
    assert study.prior_ml[held][0] != pytest.approx(full[held][0], rel=1e-9)

    paths = {k: str(tmp_path / k) for k in ("model.pt", "card.json", "train.csv")}
    train_method(study, "pairwise_ref", dict(FAST, epochs=60), 1, paths["model.pt"], paths["card.json"],
                 paths["train.csv"], card_extra={}, log=QUIET)
    assert load_model(paths["model.pt"]).priors == study.priors
    predictions = predict_method(study, paths["model.pt"], np.arange(2), str(tmp_path / "pred.csv"), log=QUIET)
    np.testing.assert_allclose(predictions.V_prior, full[~train])
    np.testing.assert_allclose(predictions.V_est_ml, predictions.v_hat * predictions.V_prior)
    ape = lambda estimate: np.mean(np.abs(estimate - predictions.gt_volume_ml) / predictions.gt_volume_ml)
    # The prior alone is off by the second cue's factor (up to e^0.4); the model reads that cue.
    assert ape(predictions.V_est_ml) < 0.6 * ape(predictions.V_prior)
