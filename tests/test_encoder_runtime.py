"""The torch-free feature runtime: numpy preprocessing equal to torch's, the ONNX export equal to the model."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import numpy as np
import pytest
import torch

from realscale import encoder_runtime, encoders, features, versions
from realscale.errors import InputError
from realscale.io import save_image

ENCODER = "efficientnet-lite0"
SCRIPTS = Path(__file__).resolve().parents[1] / "workflow_scripts"


def _image(shape, seed=0) -> np.ndarray:
    return np.random.default_rng(seed).integers(0, 256, shape, dtype=np.uint8)


@pytest.mark.parametrize("interpolation", ["bilinear", "bicubic"])
@pytest.mark.parametrize(
    "shape",
    [(168, 224, 3), (128, 128, 4), (750, 1000, 3), (301, 300, 3), (224, 299, 3), (40, 50)],
    ids=["4:3 up", "rgba square up", "phone photo down", "odd down", "crop only", "grey"],
)
def test_numpy_preprocessing_matches_torch(shape, interpolation):
    config = encoder_runtime.PreprocessConfig(
        crop_px=224, resize_px=224, mean=(0.5, 0.4, 0.3), std=(0.25, 0.5, 0.2), interpolation=interpolation
    )
    image = _image(shape)
    expected = encoders.Preprocess(config)(image).numpy()
    got = encoder_runtime.ArrayPreprocess(config)(image)
    assert got.shape == expected.shape == (3, 224, 224) and got.dtype == np.float32
    # torch builds its filter taps in float32, this module in float64: ~1e-5 on 0..1 pixels
    np.testing.assert_allclose(got, expected, atol=2e-4)
    # and far closer than a different filter would be
    other = "bicubic" if interpolation == "bilinear" else "bilinear"
    if shape[:2] != (224, 299):
        alternative = encoder_runtime.ArrayPreprocess(
            encoder_runtime.PreprocessConfig(**{**config.__dict__, "interpolation": other})
        )(image)
        assert np.abs(alternative - expected).max() > 50 * np.abs(got - expected).max()


def test_resize_weights_are_normalized_and_widen_when_shrinking():
    up = encoder_runtime.resize_weights(10, 20, "bilinear")
    down = encoder_runtime.resize_weights(40, 10, "bilinear")
    np.testing.assert_allclose(up.sum(axis=1), 1.0)
    np.testing.assert_allclose(down.sum(axis=1), 1.0)
    assert (up[5] > 0).sum() == 2  # two taps when enlarging
    assert (down[5] > 0).sum() == 8  # shrinking 4x, the triangle spans 4 input pixels each side


@pytest.fixture(scope="module")
def exported(tmp_path_factory):
    model, preprocess, _ = encoders.load_encoder(ENCODER)
    path = tmp_path_factory.mktemp("onnx") / f"{ENCODER}.onnx"
    encoders.export_onnx(model, preprocess, path, versions.feature_version(ENCODER))
    return path, model, preprocess


def test_the_exported_encoder_gives_the_models_features(exported, tmp_path):
    path, model, preprocess = exported
    images = []
    for index, shape in enumerate([(168, 224, 3), (128, 128, 4), (600, 800, 3)]):
        images.append(tmp_path / f"{index}.png")
        save_image(images[-1], _image(shape, seed=index))
    reference = features.embed_images(images, model, preprocess, batch_size=2)
    onnx = features.get_onnx_encoder(path, threads=1)
    assert onnx.name == ENCODER and onnx.dim == reference.shape[1] == 1280
    got = features.embed_images(images, onnx, onnx.preprocess, batch_size=2)
    np.testing.assert_allclose(got, reference, atol=2e-4, rtol=1e-4)
    assert np.abs(got[0] - got[1]).max() > 0.1  # distinct images stay distinct


def test_an_embedding_job_on_the_exported_encoder_never_imports_torch(exported, tmp_path):
    path, _, _ = exported
    photo = tmp_path / "photo.png"
    save_image(photo, _image((60, 80, 3)))
    code = (
        "import sys; from realscale.features import Encoding, embed_photos; "
        f"embed_photos([{str(photo)!r}], [{str(tmp_path / 'f.npy')!r}], Encoding({ENCODER!r}, onnx={str(path)!r}, threads=1)); "
        "print('torch' in sys.modules)"
    )
    out = subprocess.run([sys.executable, "-c", code], cwd=SCRIPTS, capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "False"
    assert np.load(tmp_path / "f.npy").shape == (1280,)


def test_an_exported_file_for_another_encoder_or_version_is_refused(exported):
    path, _, _ = exported
    onnx = features.get_onnx_encoder(path)
    with pytest.raises(InputError, match=f"{path.name}.*not clip-vit-b-32"):
        onnx.check("clip-vit-b-32")
    with pytest.raises(InputError, match="export it again"):
        onnx.check(ENCODER, "efficientnet-lite0/v0/pre0")
    assert onnx.check(ENCODER, versions.feature_version(ENCODER)) is onnx


def test_a_missing_broken_or_undescribed_file_is_refused_naming_it(tmp_path):
    with pytest.raises(InputError, match="absent.onnx"):
        encoder_runtime.OnnxEncoder(tmp_path / "absent.onnx")
    broken = tmp_path / "broken.onnx"
    broken.write_bytes(b"not a model")
    with pytest.raises(InputError, match="broken.onnx"):
        encoder_runtime.OnnxEncoder(broken)
    bare = tmp_path / "bare.onnx"
    with pytest.warns(DeprecationWarning):  # the TorchScript exporter, as export_onnx uses
        torch.onnx.export(torch.nn.Linear(3, 2), (torch.zeros(1, 3),), str(bare), dynamo=False)
    with pytest.raises(InputError, match="bare.onnx.*metadata"):
        encoder_runtime.OnnxEncoder(bare)


def test_the_metadata_names_the_encoder_and_its_preprocessing(exported):
    import onnx

    path, _, preprocess = exported
    meta = {entry.key: entry.value for entry in onnx.load(str(path)).metadata_props}
    described = json.loads(meta[encoder_runtime.METADATA_KEY])
    assert described["encoder"] == ENCODER and described["version"] == versions.feature_version(ENCODER)
    assert described["preprocess"]["interpolation"] == preprocess.config.interpolation == "bilinear"
