"""Tests of the Real-Scale Module: model, loss, training, prediction and real-scale meshes."""

from __future__ import annotations

import json
import math
import struct

import numpy as np
import pytest
import torch
import trimesh
from PIL import Image

from realscale.errors import ConfigError, InputError
from realscale.scale_model import (
    PairData,
    ScaleModel,
    adapted_to,
    even_view_subsample,
    load_model,
    normalized_l1,
    predict_scale,
    save_model,
)
from realscale.real_scale_mesh import scale_to_metres, write_real_scale_mesh
from realscale.reconstruct import reconstruct_to_files
from realscale.train import TrainConfig, train_scale_model, write_train_log

FAST = dict(epochs=30, lr=3e-3, hidden=(32, 16), step_size=10, gamma=0.7, device="cpu")
QUIET = lambda message: None  # noqa: E731


def mape(pred: np.ndarray, target: np.ndarray) -> float:
    return float(np.mean(np.abs(pred - target) / target))


def loglinear_case(n_photos=600, n_views=4, dim=4, seed=0) -> PairData:
    """log v depends on one photo feature and one render feature (shared by the mesh's views)."""
    rng = np.random.default_rng(seed)
    photo = rng.normal(size=(n_photos, dim)).astype(np.float32)
    mesh_latent = rng.normal(size=(n_photos, dim)).astype(np.float32)
    views = mesh_latent[:, None, :] + 0.05 * rng.normal(size=(n_photos, n_views, dim))
    log_v = 1.0 + 0.5 * photo[:, 0] - 0.4 * mesh_latent[:, 1]
    return PairData(
        photo_feats=photo,
        render_feats=views.astype(np.float32),
        photo_render=np.arange(n_photos),
        target=np.exp(log_v).astype(np.float32),
    )


@pytest.fixture(scope="module")
def case() -> PairData:
    return loglinear_case()


TRAIN, TEST = np.arange(500), np.arange(500, 600)


@pytest.fixture(scope="module")
def pairwise_model(case) -> tuple[ScaleModel, list[dict]]:
    return train_scale_model(case, TRAIN, "pairwise", TrainConfig(**FAST), log=QUIET, val_idx=TEST)


def test_pairwise_recovers_known_scale_and_beats_single_inputs(case, pairwise_model):
    model, history = pairwise_model
    v_hat, _ = predict_scale(model, case, TEST)
    assert mape(v_hat, case.target[TEST]) < 0.05
    # restore_best (the default) keeps the weights of the best validation epoch.
    assert min(row["val_loss"] for row in history) == pytest.approx(mape(v_hat, case.target[TEST]), rel=1e-5)
    assert history[-1]["train_loss"] < history[0]["train_loss"] / 3
    # The target needs both inputs, so either one alone must do much worse.
    for method in ("image_only", "render_only"):
        alone, _ = train_scale_model(case, TRAIN, method, TrainConfig(**FAST), log=QUIET)
        assert mape(predict_scale(alone, case, TEST)[0], case.target[TEST]) > 0.15


def test_adapting_to_the_test_photos_statistics_undoes_a_shift_of_their_features(case, pairwise_model):
    """predict.feature_stats: test. Features of another domain, here the test rows' features scaled and
    offset per dimension, are standardized by their own statistics: the adapted model then predicts
    on them exactly what it predicts, adapted, on the unshifted rows; unadapted it is far off."""
    model, _ = pairwise_model
    rng = np.random.default_rng(1)
    gain, offset = rng.uniform(0.5, 2.0, case.feat_dim), rng.normal(0.0, 3.0, case.feat_dim)
    photo, render = case.photo_feats.copy(), case.render_feats.copy()
    photo[TEST] = photo[TEST] * gain + offset
    render[TEST] = render[TEST] * gain + offset
    shifted = PairData(photo_feats=photo, render_feats=render, photo_render=case.photo_render, target=case.target)
    target = case.target[TEST]
    unadapted = predict_scale(model, shifted, TEST)[0]
    adapted = predict_scale(adapted_to(model, shifted, TEST), shifted, TEST)[0]
    same_domain = predict_scale(adapted_to(model, case, TEST), case, TEST)[0]
    np.testing.assert_allclose(adapted, same_domain, rtol=1e-4)
    assert mape(adapted, target) < 0.1 < mape(unadapted, target)
    # the model itself is untouched: a copy carries the new statistics
    np.testing.assert_allclose(predict_scale(model, case, TEST)[0], predict_scale(pairwise_model[0], case, TEST)[0])


def test_normalized_l1_matches_hand_value():
    pred = torch.tensor([1.5, 3.0, 2.0])
    target = torch.tensor([2.0, 2.0, 4.0])
    # |2-1.5|/2 + |2-3|/2 + |4-2|/4 = 0.25 + 0.5 + 0.5
    assert float(normalized_l1(pred, target)) == pytest.approx(1.25 / 3, rel=1e-7)


def test_view_average_is_mean_of_per_view_predictions(case, pairwise_model):
    model, _ = pairwise_model
    photos = TEST[:7]
    per_view = np.stack([predict_scale(model, case, photos, [k])[0] for k in range(case.n_views)], axis=1)
    mean, std = predict_scale(model, case, photos)
    np.testing.assert_allclose(mean, per_view.mean(axis=1), rtol=1e-6)  # float32 batching
    np.testing.assert_allclose(std, per_view.std(axis=1), rtol=1e-4, atol=1e-6)
    assert np.all(std > 0)
    sub_mean, _ = predict_scale(model, case, photos, view_idx=[0, 2])
    np.testing.assert_allclose(sub_mean, per_view[:, [0, 2]].mean(axis=1), rtol=1e-6)
    with pytest.raises(ConfigError, match="view_idx"):
        predict_scale(model, case, photos, view_idx=[case.n_views])


def test_photo_only_method_gives_one_prediction_per_photo(case):
    model, _ = train_scale_model(case, TRAIN, "image_only", TrainConfig(**{**FAST, "epochs": 2}), log=QUIET)
    mean, std = predict_scale(model, case, TEST[:5])
    assert mean.shape == (5,) and np.all(std == 0)


def test_image_direct_bounds_follow_volume_in_ml(case):
    volumes_ml = np.linspace(20.0, 800.0, case.n_photos).astype(np.float32)
    direct = PairData(case.photo_feats, None, None, volumes_ml)  # no mesh at all
    cfg = TrainConfig(**{**FAST, "epochs": 1})
    model, _ = train_scale_model(direct, TRAIN, "image_direct", cfg, log=QUIET)
    v_hat, std = predict_scale(model, direct, TEST)
    assert v_hat.shape == (len(TEST),) and np.all(std == 0)
    with pytest.raises(InputError, match="render"):
        train_scale_model(direct, TRAIN, "pairwise", cfg, log=QUIET)
    lo, hi = model.bounds
    assert lo == pytest.approx(volumes_ml[TRAIN].min() / 2, rel=1e-5)
    assert hi == pytest.approx(volumes_ml[TRAIN].max() * 2, rel=1e-5)


def test_real_scale_mesh_volume_equals_predicted_volume(tmp_path):
    canonical = trimesh.creation.box(extents=(1.0, 0.8, 0.5))  # 0.4 canonical-unit^3
    v_hat = 312.5  # mL per canonical-unit^3
    scaled = scale_to_metres(canonical, v_hat)
    assert scaled.volume * 1e6 == pytest.approx(v_hat * canonical.volume, rel=1e-9)
    assert canonical.volume == pytest.approx(0.4)  # input untouched
    # v_hat averaged over views -> V_est; the written mesh carries exactly that volume.
    per_view = np.array([250.0, 300.0, 387.5])
    src = tmp_path / "canonical.ply"
    canonical.export(src)
    out = tmp_path / "real" / "mesh.ply"
    volume_ml = write_real_scale_mesh(src, float(per_view.mean()), out)
    assert volume_ml == pytest.approx(per_view.mean() * 0.4, rel=1e-6)
    assert trimesh.load(out).volume * 1e6 == pytest.approx(per_view.mean() * 0.4, rel=1e-5)
    assert sorted(p.name for p in out.parent.iterdir()) == ["mesh.ply"]  # no temp files left
    with pytest.raises(InputError, match="v_hat"):
        scale_to_metres(canonical, -1.0)
    with pytest.raises(InputError, match="missing.ply"):
        write_real_scale_mesh(tmp_path / "missing.ply", 1.0, tmp_path / "x.ply")


def test_a_users_real_scale_mesh_carries_the_photos_colours_as_color_0(tmp_path):
    rows, cols = np.mgrid[:90, :120]
    food = ((rows - 45) / 25) ** 2 + ((cols - 60) / 40) ** 2 < 1
    photo = np.full((90, 120, 3), 245, np.uint8)  # a white plate
    photo[food] = (200, 150, 20)  # a yellow food
    Image.fromarray(photo).save(tmp_path / "photo.png")
    Image.fromarray(np.where(food, 255, 0).astype(np.uint8)).save(tmp_path / "mask.png")
    reconstruct_to_files("silhouette", tmp_path / "photo.png", tmp_path / "mask.png", tmp_path / "m.ply",
                         tmp_path / "m.json", {}, "banana_1", "f0")
    write_real_scale_mesh(tmp_path / "m.ply", 150.0, tmp_path / "banana_1.glb")
    data = (tmp_path / "banana_1.glb").read_bytes()
    length = struct.unpack("<I", data[12:16])[0]  # glTF binary: header, then the JSON chunk
    gltf = json.loads(data[20 : 20 + length])
    assert "COLOR_0" in gltf["meshes"][0]["primitives"][0]["attributes"]
    loaded = trimesh.load(tmp_path / "banana_1.glb", force="mesh")
    assert (np.asarray(loaded.visual.vertex_colors)[:, :3] == (200, 150, 20)).all()


def test_same_seed_same_predictions(case):
    cfg = TrainConfig(**{**FAST, "epochs": 2, "dropout": 0.1})
    small = np.arange(200)
    runs = [train_scale_model(case, small, "pairwise", cfg, log=QUIET)[0] for _ in range(2)]
    first, second = (predict_scale(m, case, TEST)[0] for m in runs)
    np.testing.assert_array_equal(first, second)
    other = train_scale_model(
        case, small, "pairwise", TrainConfig(**{**FAST, "epochs": 2, "seed": 1}), log=QUIET
    )[0]
    assert not np.array_equal(first, predict_scale(other, case, TEST)[0])


def test_bound_holds_for_extreme_inputs(case, pairwise_model):
    model, _ = pairwise_model
    train_log = np.log(case.target[TRAIN].astype(np.float64))
    lo, hi = model.bounds
    assert math.log(lo) == pytest.approx(train_log.min() - math.log(2), abs=1e-6)
    assert math.log(hi) == pytest.approx(train_log.max() + math.log(2), abs=1e-6)
    extreme = PairData(
        photo_feats=np.concatenate([case.photo_feats * 1e6, -case.photo_feats * 1e6]),
        render_feats=np.concatenate([case.render_feats * 1e6, -case.render_feats * 1e6]),
        photo_render=np.arange(2 * case.n_photos),
        target=np.ones(2 * case.n_photos, dtype=np.float32),
    )
    v_hat, _ = predict_scale(model, extreme, np.arange(2 * case.n_photos))
    assert np.all(np.isfinite(v_hat))
    assert v_hat.min() >= lo * (1 - 1e-6) and v_hat.max() <= hi * (1 + 1e-6)
    assert v_hat.max() > 0.9 * hi or v_hat.min() < 1.1 * lo  # saturates instead of exploding


def test_nan_features_and_targets_raise(case):
    feats = case.photo_feats.copy()
    feats[7, 1] = np.nan
    bad = PairData(feats, case.render_feats, case.photo_render, case.target)
    with pytest.raises(InputError, match=r"photo_feats.*\[7\]"):
        train_scale_model(bad, TRAIN, "pairwise", TrainConfig(**FAST), log=QUIET)
    targets = case.target.copy()
    targets[3] = 0.0
    with pytest.raises(InputError, match=r"target.*\[3\]"):
        train_scale_model(
            PairData(case.photo_feats, case.render_feats, case.photo_render, targets),
            TRAIN,
            "pairwise",
            TrainConfig(**FAST),
            log=QUIET,
        )


def test_diverging_loss_stops_naming_epoch(case):
    cfg = TrainConfig(**{**FAST, "epochs": 3, "lr": 1e30})  # weights overflow to inf -> NaN loss
    with pytest.raises(RuntimeError, match="epoch 1"):
        train_scale_model(case, TRAIN, "pairwise", cfg, log=QUIET)


def test_empty_training_set_and_bad_method_raise(case):
    with pytest.raises(InputError, match="empty training set"):
        train_scale_model(case, [], "pairwise", TrainConfig(**FAST), log=QUIET)
    with pytest.raises(ConfigError, match="method"):
        train_scale_model(case, TRAIN, "pairwize", TrainConfig(**FAST), log=QUIET)
    with pytest.raises(InputError, match="geom"):
        train_scale_model(case, TRAIN, "pairwise_geom", TrainConfig(**FAST), log=QUIET)


def test_pairwise_geom_learns_a_geometric_cue_that_pairwise_cannot(tmp_path):
    rng = np.random.default_rng(3)
    n, views, dim = 600, 3, 32
    area = rng.uniform(0.05, 0.6, size=n)  # mask area fraction
    geom = np.stack([area, rng.uniform(size=n), rng.uniform(size=n)], axis=1).astype(np.float32)
    data = PairData(
        photo_feats=rng.normal(size=(n, dim)).astype(np.float32),  # carry no information
        render_feats=rng.normal(size=(n, views, dim)).astype(np.float32),
        photo_render=np.arange(n),
        target=(50.0 * area**1.5).astype(np.float32),
        geom=geom,
    )
    cfg = TrainConfig(**FAST)
    with_cues, _ = train_scale_model(data, TRAIN, "pairwise_geom", cfg, log=QUIET)
    without, _ = train_scale_model(data, TRAIN, "pairwise", cfg, log=QUIET)
    err_with = mape(predict_scale(with_cues, data, TEST)[0], data.target[TEST])
    err_without = mape(predict_scale(without, data, TEST)[0], data.target[TEST])
    assert err_with < 0.10
    assert err_without > 3 * err_with
    save_model(with_cues, tmp_path / "geom.pt")
    reloaded = load_model(tmp_path / "geom.pt")
    np.testing.assert_array_equal(
        predict_scale(reloaded, data, TEST)[0], predict_scale(with_cues, data, TEST)[0]
    )
    no_cues = PairData(data.photo_feats, data.render_feats, data.photo_render, data.target)
    with pytest.raises(InputError, match="geom"):
        predict_scale(reloaded, no_cues, TEST)


def test_a_cue_constant_in_training_cannot_move_a_test_prediction():
    # Training photos never had a coin (has_ref 0); a test photo has one. The cue's weights
    # learned nothing, so the prediction must be the same with or without it.
    rng = np.random.default_rng(4)
    n, views, dim = 600, 3, 8
    area = rng.uniform(0.05, 0.6, size=n)
    geom = np.stack([area, np.zeros(n)], axis=1).astype(np.float32)
    data = PairData(
        photo_feats=rng.normal(size=(n, dim)).astype(np.float32),
        render_feats=rng.normal(size=(n, views, dim)).astype(np.float32),
        photo_render=np.arange(n),
        target=(50.0 * area**1.5).astype(np.float32),
        geom=geom,
    )
    model, _ = train_scale_model(data, TRAIN, "pairwise_geom", TrainConfig(**FAST), log=QUIET)
    with_coin = PairData(data.photo_feats, data.render_feats, data.photo_render, data.target, geom=geom.copy())
    with_coin.geom[TEST, 1] = 5.0
    np.testing.assert_array_equal(predict_scale(model, with_coin, TEST)[0], predict_scale(model, data, TEST)[0])
    # A cue that did vary in training does move it.
    moved = PairData(data.photo_feats, data.render_feats, data.photo_render, data.target, geom=geom.copy())
    moved.geom[TEST, 0] *= 2.0
    assert not np.allclose(predict_scale(model, moved, TEST)[0], predict_scale(model, data, TEST)[0])


def test_save_load_round_trip(tmp_path, case, pairwise_model):
    model, _ = pairwise_model
    path = tmp_path / "model.pt"
    save_model(model, path)
    loaded = load_model(path)
    assert loaded.method == "pairwise" and loaded.feat_dim == case.feat_dim
    assert loaded.config["epochs"] == FAST["epochs"] and loaded.bounds == model.bounds
    np.testing.assert_array_equal(predict_scale(loaded, case, TEST)[0], predict_scale(model, case, TEST)[0])
    assert [p.name for p in tmp_path.iterdir()] == ["model.pt"]
    broken = tmp_path / "broken.pt"
    broken.write_bytes(b"not a checkpoint")
    with pytest.raises(InputError, match="broken.pt"):
        load_model(broken)
    narrow = PairData(case.photo_feats[:, :2], case.render_feats[:, :, :2], case.photo_render, case.target)
    with pytest.raises(InputError, match="encoder"):
        predict_scale(loaded, narrow, TEST)


def test_train_log(tmp_path, pairwise_model):
    import pandas as pd

    _, history = pairwise_model
    write_train_log(history, tmp_path / "train.csv")
    table = pd.read_csv(tmp_path / "train.csv")
    assert list(table.columns) == ["epoch", "train_loss", "val_loss", "lr", "seconds"]
    assert table["epoch"].tolist() == list(range(1, FAST["epochs"] + 1))
    # StepLR: x0.7 every 10 epochs.
    assert table["lr"].iloc[10] == pytest.approx(FAST["lr"] * 0.7)


def test_training_logs_progress(case):
    lines: list[str] = []
    train_scale_model(case, TRAIN[:50], "pairwise", TrainConfig(**{**FAST, "epochs": 3}), log=lines.append)
    assert any("epoch 3/3" in line and "loss" in line and "lr" in line for line in lines)


def test_even_view_subsample():
    np.testing.assert_array_equal(even_view_subsample(75, 25), np.arange(0, 75, 3))
    np.testing.assert_array_equal(even_view_subsample(10, 10), np.arange(10))
    assert len(even_view_subsample(75, 7)) == 7
    with pytest.raises(ConfigError):
        even_view_subsample(5, 6)


def test_an_ensemble_is_its_seeds_members_averaged_in_log_space_and_round_trips(tmp_path, case):
    import pandas as pd

    small, cfg = np.arange(200), {**FAST, "epochs": 3, "dropout": 0.1}
    singles = [train_scale_model(case, small, "pairwise", TrainConfig(**cfg, seed=s), log=QUIET)[0] for s in (4, 5, 6)]
    ensemble, history = train_scale_model(case, small, "pairwise", TrainConfig(**cfg, seed=4, ensemble=3), log=QUIET)
    # Member k is the single model of seed 4 + k; the ensemble's v is their geometric mean per pair.
    logs = np.log([predict_scale(m, case, TEST, view_idx=[0])[0] for m in singles])
    got = predict_scale(ensemble, case, TEST, view_idx=[0])[0]
    np.testing.assert_allclose(np.log(got), logs.mean(axis=0), rtol=0, atol=1e-5)
    assert not np.allclose(logs[0], logs[1])  # the members differ, so the mean is not one of them
    assert [m["seed"] for m in ensemble.info["members"]] == [4, 5, 6] and ensemble.info["best_epoch"] is None
    save_model(ensemble, tmp_path / "model.pt")
    loaded = load_model(tmp_path / "model.pt")
    np.testing.assert_array_equal(predict_scale(loaded, case, TEST)[0], predict_scale(ensemble, case, TEST)[0])
    # Adapting to the test photos' statistics moves every member.
    shifted = PairData(case.photo_feats + 3.0, case.render_feats, case.photo_render, case.target)
    adapted = adapted_to(loaded, shifted, TEST)
    assert all(torch.equal(m.feat_mean, adapted.net.members[0].feat_mean) for m in adapted.net.members)
    assert not torch.equal(adapted.net.members[2].feat_mean, loaded.net.members[2].feat_mean)
    write_train_log(history, tmp_path / "train.csv")
    table = pd.read_csv(tmp_path / "train.csv")
    assert list(table.columns) == ["member", "epoch", "train_loss", "val_loss", "lr", "seconds"]
    assert table.member.tolist() == [0] * 3 + [1] * 3 + [2] * 3
    with pytest.raises(ConfigError, match="ensemble"):
        TrainConfig(ensemble=0).validate()
