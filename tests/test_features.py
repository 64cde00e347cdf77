"""Feature step: batched embedding, render-dir order, atomic .npy outputs, refusals that name files."""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
import pytest
import torch

from realscale import features
from realscale.errors import InputError
from realscale.io import save_image, save_npy

torch.set_num_threads(2)
ENCODER = "efficientnet-lite0"
DIM = 1280


def _pattern(seed: int, size=(96, 128)) -> np.ndarray:
    """A distinct, reproducible photo-like image: smooth colour blobs."""
    rng = np.random.default_rng(seed)
    yy, xx = np.mgrid[0 : size[0], 0 : size[1]] / max(size)
    image = np.zeros((*size, 3))
    for _ in range(4):
        cy, cx, r = rng.uniform(0, 1, 3)
        blob = np.exp(-((yy - cy) ** 2 + (xx - cx) ** 2) / (0.02 + 0.05 * r))
        image += blob[..., None] * rng.uniform(0, 255, 3)
    return np.clip(image, 0, 255).astype(np.uint8)


@pytest.fixture(scope="module")
def encoder():
    return features.get_encoder(ENCODER, device="cpu")


@pytest.fixture()
def photos(tmp_path) -> list[Path]:
    paths = []
    for seed in range(3):
        paths.append(tmp_path / f"photo{seed}.png")
        save_image(paths[-1], _pattern(seed))
    return paths


def _render_dir(folder: Path, order: list[int]) -> Path:
    folder.mkdir(parents=True, exist_ok=True)
    views = []
    for seed in order:
        save_image(folder / f"view_{seed:03d}.png", _pattern(100 + seed))
        views.append({"file": f"view_{seed:03d}.png", "azimuth_deg": 30.0 * seed})
    (folder / "views.json").write_text(json.dumps(views))
    return folder


def test_embed_images_files_and_arrays_agree(encoder, photos):
    model, preprocess, dim = encoder
    from_files = features.embed_images(photos, model, preprocess, batch_size=2)
    from_arrays = features.embed_images([_pattern(s) for s in range(3)], model, preprocess, batch_size=2)
    assert from_files.shape == (3, dim) and from_files.dtype == np.float32
    np.testing.assert_array_equal(from_files, from_arrays)
    assert not np.allclose(from_files[0], from_files[1])


def test_batch_size_does_not_change_features(encoder, photos):
    model, preprocess, _ = encoder
    one = features.embed_images(photos, model, preprocess, batch_size=1)
    three = features.embed_images(photos, model, preprocess, batch_size=3)
    np.testing.assert_allclose(one, three, rtol=1e-4, atol=1e-5)


def test_embed_photo_writes_vector_and_is_byte_identical_on_rerun(encoder, photos, tmp_path):
    model, preprocess, _ = encoder
    first, second = tmp_path / "a" / "f.npy", tmp_path / "b" / "f.npy"
    features.embed_photos([photos[1]], [first], features.Encoding(ENCODER, device="cpu", threads=2))
    features.embed_photos([photos[1]], [second], features.Encoding(ENCODER, device="cpu", threads=2))
    assert first.read_bytes() == second.read_bytes()
    vector = features.check_features(first, DIM)
    assert vector.shape == (DIM,) and vector.dtype == np.float32
    np.testing.assert_allclose(vector, features.embed_images([photos[1]], model, preprocess)[0], atol=1e-5)


def test_embed_photos_writes_one_file_each(photos, tmp_path):
    outs = [tmp_path / "out" / f"{p.stem}.npy" for p in photos]
    features.embed_photos(photos, outs, features.Encoding(ENCODER, device="cpu", batch_size=2))
    rows = [features.check_features(o, DIM) for o in outs]
    assert not np.allclose(rows[0], rows[2])
    with pytest.raises(ValueError):
        features.embed_photos(photos, outs[:1], features.Encoding(ENCODER))


def test_item_photos_are_one_array_in_photo_order(photos, tmp_path):
    out = tmp_path / "item.npy"
    features.embed_item(photos, {}, out, {}, features.Encoding(ENCODER, device="cpu", batch_size=2))
    stacked = features.check_features(out, DIM, m=len(photos))
    reversed_out = tmp_path / "reversed.npy"
    features.embed_item(photos[::-1], {}, reversed_out, {}, features.Encoding(ENCODER, device="cpu", batch_size=2))
    np.testing.assert_allclose(features.check_features(reversed_out, DIM, m=len(photos)), stacked[::-1], atol=1e-5)


def test_item_render_sets_match_embedding_each_set_alone(photos, tmp_path):
    first = _render_dir(tmp_path / "f00", [0, 1, 2])
    second = _render_dir(tmp_path / "f01", [2, 1, 0])
    outs = {"silhouette": tmp_path / "sil.npy", "oracle": tmp_path / "ora.npy"}
    features.embed_item(
        photos, {"silhouette": [first, second], "oracle": [second]}, tmp_path / "photos.npy", outs,
        features.Encoding(ENCODER, device="cpu", batch_size=8),
    )
    stack = np.load(outs["silhouette"])
    assert stack.shape == (2, 3, DIM) and np.load(outs["oracle"]).shape == (1, 3, DIM)
    features.embed_render_dir(second, tmp_path / "alone.npy", features.Encoding(ENCODER, device="cpu", batch_size=8))
    np.testing.assert_allclose(stack[1], np.load(tmp_path / "alone.npy"), atol=1e-6)
    np.testing.assert_allclose(stack[0], stack[1][::-1], atol=1e-5)


def test_item_render_sets_with_different_view_counts_are_refused(photos, tmp_path):
    sets = [_render_dir(tmp_path / "f00", [0, 1, 2]), _render_dir(tmp_path / "f01", [0, 1])]
    with pytest.raises(InputError, match="f01/views.json lists 2 views"):
        features.embed_item(photos, {"silhouette": sets}, tmp_path / "p.npy", {"silhouette": tmp_path / "r.npy"}, features.Encoding(ENCODER))
    assert not (tmp_path / "p.npy").exists()


def test_render_dir_rows_follow_views_json_order(tmp_path):
    forward = _render_dir(tmp_path / "fwd", [0, 1, 2, 3])
    backward = _render_dir(tmp_path / "bwd", [3, 2, 1, 0])
    features.embed_render_dir(forward, tmp_path / "fwd.npy", features.Encoding(ENCODER, device="cpu", batch_size=3))
    features.embed_render_dir(backward, tmp_path / "bwd.npy", features.Encoding(ENCODER, device="cpu", batch_size=3),
                              expected_views=4)
    rows_fwd = features.check_features(tmp_path / "fwd.npy", DIM, m=4)
    rows_bwd = features.check_features(tmp_path / "bwd.npy", DIM, m=4)
    np.testing.assert_allclose(rows_fwd, rows_bwd[::-1], atol=1e-5)
    assert not np.allclose(rows_fwd[0], rows_fwd[3])


def test_render_dir_problems_name_views_json(tmp_path):
    folder = _render_dir(tmp_path / "r", [0, 1])
    with pytest.raises(InputError, match="lists 2 views, expected 3"):
        features.embed_render_dir(folder, tmp_path / "x.npy", features.Encoding(ENCODER), expected_views=3)
    (folder / "views.json").write_text(json.dumps([{"file": "../escape.png"}]))
    with pytest.raises(InputError, match="views.json"):
        features.embed_render_dir(folder, tmp_path / "x.npy", features.Encoding(ENCODER))
    (folder / "views.json").unlink()
    with pytest.raises(InputError, match="views.json"):
        features.embed_render_dir(folder, tmp_path / "x.npy", features.Encoding(ENCODER))
    assert not (tmp_path / "x.npy").exists()


def test_undecodable_image_is_named_and_nothing_written(photos, tmp_path):
    broken = tmp_path / "broken.png"
    broken.write_bytes(b"\x89PNG\r\n\x1a\n not really")
    out = tmp_path / "feat.npy"
    with pytest.raises(InputError, match="broken.png"):
        features.embed_photos([broken], [out], features.Encoding(ENCODER, device="cpu"))
    assert not out.exists() and not list(tmp_path.glob(".feat*"))


class _NanForBrightImages(torch.nn.Module):
    """A stand-in encoder that breaks (NaN) on bright inputs, like an overflowing model would."""

    dim = 4

    def forward(self, batch):
        out = batch.mean(dim=(2, 3)).repeat(1, 2)[:, :4]
        out[batch.mean(dim=(1, 2, 3)) > 0.5] = float("nan")
        return out


def test_nan_features_are_refused_naming_the_image(tmp_path):
    from realscale.encoders import Preprocess, PreprocessConfig

    preprocess = Preprocess(PreprocessConfig(crop_px=16, resize_px=16, mean=(0, 0, 0), std=(1, 1, 1)))
    dark, bright = tmp_path / "dark.png", tmp_path / "bright.png"
    save_image(dark, np.zeros((20, 20, 3), np.uint8))
    save_image(bright, np.full((20, 20, 3), 250, np.uint8))
    assert features.embed_images([dark], _NanForBrightImages(), preprocess).shape == (1, 4)
    with pytest.raises(InputError, match="bright.png"):
        features.embed_images([dark, dark, bright], _NanForBrightImages(), preprocess, batch_size=2)


def test_check_features_refuses_wrong_shape_and_nan(tmp_path):
    path = tmp_path / "feat.npy"
    save_npy(path, np.zeros((5, DIM)))
    assert features.check_features(path, DIM, m=5).shape == (5, DIM)
    with pytest.raises(InputError, match="feat.npy"):
        features.check_features(path, DIM, m=25)
    with pytest.raises(InputError, match="feat.npy"):
        features.check_features(path, 768)
    with pytest.raises(InputError, match="feat.npy"):
        features.check_features(path, DIM)  # a render set where a photo vector is expected
    nan_path = tmp_path / "nan.npy"
    np.save(nan_path, np.full((DIM,), np.nan, np.float32))
    with pytest.raises(InputError, match="nan.npy"):
        features.check_features(nan_path, DIM)


def test_get_encoder_loads_each_model_once(monkeypatch):
    calls = []
    from realscale import encoders

    real = encoders.load_encoder

    def counting(*args, **kwargs):
        calls.append(args)
        return real(*args, **kwargs)

    monkeypatch.setattr(features, "_ENCODER_CACHE", {})
    monkeypatch.setattr(encoders, "load_encoder", counting)
    first = features.get_encoder(ENCODER, device="cpu")
    second = features.get_encoder(ENCODER, device="auto" if not torch.cuda.is_available() else "cpu")
    assert first is second and len(calls) == 1
