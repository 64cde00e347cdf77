"""Encoders: real ImageNet classifications, the transformer loading path, clear weight errors."""

from __future__ import annotations

import math
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest
import torch

from realscale import encoders
from realscale.errors import ConfigError, InputError
from realscale.io import load_image

torch.set_num_threads(2)
pytestmark = [
    pytest.mark.filterwarnings("ignore:.*use_nodes.*:DeprecationWarning"),
    pytest.mark.xdist_group("encoders"),  # one worker builds the module's fixtures
]

# ImageNet-1k class ids.
FOOD_CLASSES = {"orange": 950, "lemon": 951, "granny_smith": 948, "bagel": 931, "banana": 954}
TOP_K = 5
RENDER_PX = 224
RENDER_SAMPLES = 24


# --------------------------------------------------------------------------- Cycles food photos


def _material(bpy, name, color, roughness, bump_texture="noise", bump_scale=40.0, bump_strength=0.3, tint=None):
    """Principled material with a procedural bump (peel pores, crust) and optional colour noise."""
    material = bpy.data.materials.new(name)
    material.use_nodes = True
    nodes, links = material.node_tree.nodes, material.node_tree.links
    bsdf = nodes["Principled BSDF"]
    bsdf.inputs["Base Color"].default_value = (*color, 1.0)
    bsdf.inputs["Roughness"].default_value = roughness
    voronoi = bump_texture == "voronoi"
    texture = nodes.new("ShaderNodeTexVoronoi" if voronoi else "ShaderNodeTexNoise")
    texture.inputs["Scale"].default_value = bump_scale
    bump = nodes.new("ShaderNodeBump")
    bump.inputs["Strength"].default_value = bump_strength
    links.new(texture.outputs["Distance" if voronoi else "Fac"], bump.inputs["Height"])
    links.new(bump.outputs["Normal"], bsdf.inputs["Normal"])
    if tint is not None:
        low, high, scale = tint
        noise = nodes.new("ShaderNodeTexNoise")
        noise.inputs["Scale"].default_value = scale
        ramp = nodes.new("ShaderNodeValToRGB")
        ramp.color_ramp.elements[0].color = (*low, 1.0)
        ramp.color_ramp.elements[1].color = (*high, 1.0)
        links.new(noise.outputs["Fac"], ramp.inputs["Fac"])
        links.new(ramp.outputs["Color"], bsdf.inputs["Base Color"])
    return material


def _finish(obj, material):
    obj.data.materials.append(material)
    for polygon in obj.data.polygons:
        polygon.use_smooth = True
    return obj


def _banana_mesh(n_len=48, n_ring=10, length=3.6, radius=0.36):
    """A tube tapered at both ends, bent along a 70 degree arc, with five shallow ridges."""
    arc = math.radians(70)
    bend_radius = length / arc
    verts, faces = [], []
    for i in range(n_len + 1):
        t = i / n_len
        angle = -arc / 2 + arc * t
        cx, cz = bend_radius * math.sin(angle), bend_radius * (1 - math.cos(angle))
        r = radius * max(0.12, math.sin(math.pi * t) ** 0.6)
        nx, nz = -math.sin(angle), math.cos(angle)
        for j in range(n_ring):
            phi = 2 * math.pi * j / n_ring
            ridge = 1.0 + 0.06 * math.cos(5 * phi)
            u, v = math.cos(phi) * r * ridge, math.sin(phi) * r * ridge
            verts.append((cx + u * nx, v, cz + u * nz))
    for i in range(n_len):
        for j in range(n_ring):
            a, b = i * n_ring + j, i * n_ring + (j + 1) % n_ring
            faces.append((a, b, b + n_ring, a + n_ring))
    faces.append(tuple(range(n_ring))[::-1])
    faces.append(tuple(range(n_len * n_ring, n_len * n_ring + n_ring)))
    return verts, faces


def _add_food(bpy, kind):
    ops, scene = bpy.ops, bpy.context.scene
    if kind == "orange":  # three oranges, pored peel
        peel = _material(bpy, "peel", (0.75, 0.2, 0.0), 0.6, "voronoi", 45.0, 1.0)
        for x, y in ((-1.05, 0.3), (1.05, 0.4), (0.0, -0.6)):
            ops.mesh.primitive_uv_sphere_add(radius=1.0, segments=64, ring_count=32, location=(x, y, 0.97))
            _finish(bpy.context.object, peel)
    elif kind == "lemon":  # ellipsoid with pointed ends
        ops.mesh.primitive_uv_sphere_add(radius=1.0, segments=64, ring_count=32, location=(0, 0, 0.8))
        lemon = bpy.context.object
        lemon.scale = (1.35, 0.82, 0.82)
        for vertex in lemon.data.vertices:
            x = vertex.co.x
            taper = 0.75 + 0.25 * math.sqrt(max(0.0, 1 - x * x)) ** 0.5
            vertex.co.y *= taper
            vertex.co.z *= taper
            vertex.co.x = x * (1 + 0.12 * abs(x) ** 6)
        _finish(lemon, _material(bpy, "lemon", (0.95, 0.78, 0.02), 0.4, "voronoi", 70.0, 0.25))
    elif kind == "granny_smith":  # green apple with dimples and a stem
        ops.mesh.primitive_uv_sphere_add(radius=1.0, segments=64, ring_count=32, location=(0, 0, 0.9))
        apple = bpy.context.object
        apple.scale = (1, 1, 0.9)
        for vertex in apple.data.vertices:
            d = math.hypot(vertex.co.x, vertex.co.y)
            if d < 0.45:
                vertex.co.z -= math.copysign(0.25 * (1 - d / 0.45) ** 2, vertex.co.z)
        skin = _material(bpy, "apple", (0.35, 0.7, 0.1), 0.3, "noise", 30.0, 0.05,
                         tint=((0.30, 0.62, 0.08), (0.45, 0.78, 0.15), 6.0))
        _finish(apple, skin)
        ops.mesh.primitive_cylinder_add(radius=0.04, depth=0.45, location=(0.03, 0, 1.75), rotation=(0, 0.25, 0))
        _finish(bpy.context.object, _material(bpy, "stem", (0.25, 0.15, 0.05), 0.7))
    elif kind == "bagel":
        ops.mesh.primitive_torus_add(major_radius=1.0, minor_radius=0.5, major_segments=64,
                                     minor_segments=32, location=(0, 0, 0.4))
        bagel = bpy.context.object
        bagel.scale = (1, 1, 0.75)
        _finish(bagel, _material(bpy, "crust", (0.6, 0.33, 0.1), 0.55, "noise", 25.0, 0.3,
                                 tint=((0.45, 0.22, 0.06), (0.75, 0.5, 0.2), 5.0)))
    elif kind == "banana":
        verts, faces = _banana_mesh()
        mesh = bpy.data.meshes.new("banana")
        mesh.from_pydata(verts, [], faces)
        mesh.update()
        banana = bpy.data.objects.new("banana", mesh)
        scene.collection.objects.link(banana)
        banana.location, banana.rotation_euler = (0, 0, 0.2), (0, 0, 0.3)
        _finish(banana, _material(bpy, "banana", (0.95, 0.75, 0.05), 0.45, "noise", 20.0, 0.05,
                                  tint=((0.85, 0.65, 0.03), (0.98, 0.82, 0.1), 3.0)))
    else:
        raise ValueError(kind)


def render_food_photo(kind: str, out_png: Path) -> None:
    """A Cycles (CPU) photo of a procedural food on a white table, seen from 35 degrees up."""
    import bpy

    bpy.ops.wm.read_factory_settings(use_empty=True)
    scene = bpy.context.scene
    scene.render.engine = "CYCLES"
    scene.cycles.device = "CPU"
    scene.cycles.samples = RENDER_SAMPLES
    scene.cycles.use_denoising = False
    scene.cycles.seed = 0
    scene.render.resolution_x = scene.render.resolution_y = RENDER_PX
    scene.render.resolution_percentage = 100
    scene.render.image_settings.file_format = "PNG"
    scene.view_settings.view_transform = "Standard"
    world = bpy.data.worlds.new("world")
    scene.world = world
    world.use_nodes = True
    world.node_tree.nodes["Background"].inputs["Color"].default_value = (0.9, 0.9, 0.9, 1)
    world.node_tree.nodes["Background"].inputs["Strength"].default_value = 0.6
    bpy.ops.mesh.primitive_plane_add(size=30)
    bpy.context.object.data.materials.append(_material(bpy, "table", (0.85, 0.85, 0.83), 0.8, bump_strength=0.02))
    _add_food(bpy, kind)
    sun = bpy.data.objects.new("sun", bpy.data.lights.new("sun", "SUN"))
    sun.data.energy = 2.2
    sun.rotation_euler = (math.radians(40), math.radians(15), math.radians(30))
    scene.collection.objects.link(sun)
    camera = bpy.data.objects.new("camera", bpy.data.cameras.new("camera"))
    scene.collection.objects.link(camera)
    scene.camera = camera
    camera.data.lens = 50
    distance = 6.0 if kind in ("banana", "orange") else 4.5
    elevation = math.radians(35)
    camera.location = (0, -distance * math.cos(elevation), 0.7 + distance * math.sin(elevation))
    camera.rotation_euler = (math.radians(90) - elevation, 0, 0)
    scene.render.filepath = str(out_png)
    bpy.ops.render.render(write_still=True)


@pytest.fixture(scope="module")
def food_photos(tmp_path_factory) -> dict[str, Path]:
    pytest.importorskip("bpy")
    folder = tmp_path_factory.mktemp("food")
    photos = {}
    for kind in FOOD_CLASSES:
        photos[kind] = folder / f"{kind}.png"
        render_food_photo(kind, photos[kind])
    return photos


@pytest.fixture(scope="module")
def lite0():
    return encoders.load_encoder("efficientnet-lite0")


def _true_class_log_probs(model, preprocess, photos) -> np.ndarray:
    batch = torch.stack([preprocess(load_image(photos[kind])) for kind in FOOD_CLASSES])
    log_probs = encoders.classify_logits(model, batch).log_softmax(-1)
    return log_probs, np.array([log_probs[i, c].item() for i, c in enumerate(FOOD_CLASSES.values())])


def test_efficientnet_lite0_classifies_rendered_foods(lite0, food_photos):
    model, preprocess, dim = lite0
    assert dim == 1280
    log_probs, _ = _true_class_log_probs(model, preprocess, food_photos)
    for i, (kind, class_id) in enumerate(FOOD_CLASSES.items()):
        top = log_probs[i].topk(TOP_K).indices.tolist()
        assert class_id in top, f"{kind}: ImageNet {class_id} not in top-{TOP_K} {top}"


@pytest.mark.parametrize("name, size", [("efficientnet-lite1", 240), ("efficientnet-lite2", 260)])
def test_larger_efficientnet_lites_ship_real_weights_at_their_own_input_size(name, size, food_photos):
    model, preprocess, dim = encoders.load_encoder(name)
    assert dim == 1280 and preprocess.config.crop_px == size
    assert preprocess(np.full((90, 160, 3), 50, np.uint8)).shape == (3, size, size)
    log_probs, true = _true_class_log_probs(model, preprocess, food_photos)
    # ImageNet weights, not random ones (whose true-class log-probability is about log(1/1000) = -6.9):
    # the distinct foods come out first, and the round citrus renders not far behind
    for i, (kind, class_id) in enumerate(FOOD_CLASSES.items()):
        if kind in ("granny_smith", "bagel", "banana"):
            assert int(log_probs[i].argmax()) == class_id, kind
    assert true.mean() > -3.0


def test_lite_normalization_beats_imagenet_mean_std(lite0, food_photos):
    """The TF scaling (x - 127) / 128 fits these weights better than ImageNet mean/std."""
    model, preprocess, _ = lite0
    imagenet = encoders.Preprocess(
        replace(preprocess.config, mean=encoders.IMAGENET_MEAN, std=encoders.IMAGENET_STD)
    )
    _, with_lite = _true_class_log_probs(model, preprocess, food_photos)
    _, with_imagenet = _true_class_log_probs(model, imagenet, food_photos)
    assert with_lite.sum() > with_imagenet.sum()


def test_encoder_is_frozen_and_embeds(lite0):
    model, preprocess, dim = lite0
    model.train()
    assert not model.training and not model.backbone.training
    assert not any(p.requires_grad for p in model.parameters())
    batch = torch.stack([preprocess(np.full((90, 160, 3), v, np.uint8)) for v in (0, 128)])
    assert batch.shape == (2, 3, 224, 224)
    out = model(batch)
    assert out.shape == (2, dim) and out.dtype == torch.float32
    assert not torch.equal(out[0], out[1])


# --------------------------------------------------------------------------- preprocessing


def test_preprocess_resizes_short_side_and_centre_crops():
    pre = encoders.Preprocess(encoders.PreprocessConfig(crop_px=32, resize_px=32, mean=(0, 0, 0), std=(1, 1, 1)))
    image = np.zeros((64, 128, 3), np.uint8)
    image[:, :16] = 255  # left eighth white: the centre crop must drop it
    out = pre(image)
    assert out.shape == (3, 32, 32)
    assert float(out.max()) < 0.01


def test_preprocess_composites_alpha_onto_background():
    pre = encoders.Preprocess(
        encoders.PreprocessConfig(crop_px=8, resize_px=8, mean=(0, 0, 0), std=(1, 1, 1), background_rgb=(255, 0, 0))
    )
    rgba = np.zeros((8, 8, 4), np.uint8)  # fully transparent black
    out = pre(rgba)
    assert torch.allclose(out[:, 0, 0], torch.tensor([1.0, 0.0, 0.0]))


def test_preprocess_accepts_pil_and_array_alike():
    from PIL import Image

    pre = encoders.Preprocess(encoders.encoder_spec("clip-vit-b-32").preprocess)
    array = np.random.default_rng(0).integers(0, 256, (50, 70, 3), dtype=np.uint8)
    assert torch.equal(pre(array), pre(Image.fromarray(array)))


def test_preprocess_refuses_bad_arrays():
    pre = encoders.Preprocess(encoders.encoder_spec("efficientnet-lite0").preprocess)
    with pytest.raises(InputError):
        pre(np.zeros((10, 10, 3), np.float32))
    with pytest.raises(InputError):
        pre(np.zeros((10, 10, 2), np.uint8))


# --------------------------------------------------------------------------- transformer encoders


def _tiny_transformer(family: str, crop_px: int = 336):
    import transformers

    if family == "clip":
        config = transformers.CLIPVisionConfig(
            hidden_size=32, intermediate_size=64, num_hidden_layers=2, num_attention_heads=2,
            image_size=crop_px, patch_size=crop_px // 7, projection_dim=24,
        )
        return transformers.CLIPVisionModelWithProjection(config), 24
    if family == "dinov2":
        config = transformers.Dinov2Config(
            hidden_size=32, num_hidden_layers=2, num_attention_heads=2, image_size=56, patch_size=14
        )
        return transformers.Dinov2Model(config), 32
    config = transformers.ViTConfig(
        hidden_size=32, intermediate_size=64, num_hidden_layers=2, num_attention_heads=2,
        image_size=224, patch_size=32,
    )
    return transformers.ViTModel(config), 32


@pytest.mark.parametrize("name", ["clip-vit-l-14-336", "clip-vit-b-32", "dinov2-vits14", "deit-s"])
def test_transformer_encoder_loads_local_folder(tmp_path, name):
    """Tiny RANDOM weights saved with save_pretrained load through the real loading code."""
    torch.manual_seed(0)
    spec = encoders.encoder_spec(name)
    net, want_dim = _tiny_transformer(spec.family, spec.preprocess.crop_px)
    net.save_pretrained(tmp_path / name)
    model, preprocess, dim = encoders.load_encoder(name, weights=tmp_path / name)
    assert dim == want_dim == model.dim
    images = [np.full((60, 80, 3), v, np.uint8) for v in (30, 200, 90)]
    batch = torch.stack([preprocess(im) for im in images])
    assert batch.shape[-1] == encoders.encoder_spec(name).preprocess.crop_px
    out = model(batch)
    assert out.shape == (3, dim)
    assert torch.isfinite(out).all() and not torch.allclose(out[0], out[1])
    assert not any(p.requires_grad for p in model.parameters())


def test_clip_loads_single_checkpoint_file(tmp_path):
    from safetensors.torch import save_file

    torch.manual_seed(0)
    net, dim = _tiny_transformer("clip")
    net.save_pretrained(tmp_path / "folder")
    net.config.to_json_file(tmp_path / "config.json")
    save_file({k: v.contiguous() for k, v in net.state_dict().items()}, tmp_path / "ckpt.safetensors")
    from_file, preprocess, _ = encoders.load_encoder("clip-vit-l-14-336", weights=tmp_path / "ckpt.safetensors")
    from_folder, _, _ = encoders.load_encoder("clip-vit-l-14-336", weights=tmp_path / "folder")
    batch = preprocess(np.full((40, 40, 3), 77, np.uint8))[None]
    assert torch.equal(from_file(batch), from_folder(batch))


def test_checkpoint_for_another_model_is_refused(tmp_path):
    torch.save({"unrelated.weight": torch.zeros(2)}, tmp_path / "bad.pt")
    with pytest.raises(InputError, match="bad.pt"):
        encoders.load_encoder("clip-vit-b-32", weights=tmp_path / "bad.pt")


def test_missing_hub_weights_explain_how_to_provide_them(monkeypatch):
    spec = encoders.encoder_spec("clip-vit-l-14-336")
    monkeypatch.setitem(encoders._SPECS, spec.name, replace(spec, hub_id="realscale-tests/not-a-model"))
    monkeypatch.setenv("HF_HUB_OFFLINE", "1")
    monkeypatch.delenv(encoders.WEIGHTS_DIR_ENV, raising=False)
    with pytest.raises(encoders.MissingWeightsError) as caught:
        encoders.load_encoder(spec.name)
    message = str(caught.value)
    for needle in (encoders.WEIGHTS_CONFIG_KEY, encoders.WEIGHTS_DIR_ENV, "save_pretrained", "config.json", "offline"):
        assert needle in message


def test_missing_weights_path_is_named(tmp_path):
    with pytest.raises(encoders.MissingWeightsError, match="nowhere"):
        encoders.load_encoder("dinov2-vits14", weights=tmp_path / "nowhere")


def test_weights_dir_env_is_used(tmp_path, monkeypatch):
    torch.manual_seed(0)
    net, dim = _tiny_transformer("dinov2")
    net.save_pretrained(tmp_path / "dinov2-vits14")
    monkeypatch.setenv(encoders.WEIGHTS_DIR_ENV, str(tmp_path))
    assert encoders.load_encoder("dinov2-vits14")[2] == dim


def test_registry_and_versions():
    names = encoders.available_encoders()
    assert names[0] == encoders.DEFAULT_ENCODER
    assert {"efficientnet-lite0", "efficientnet-lite1", "efficientnet-lite2", "clip-vit-l-14-336", "clip-vit-b-32",
            "dinov2-vits14", "deit-s"} <= set(names)
    assert len({encoders.encoder_version(n) for n in names}) == len(names)
    assert encoders.ENCODER_VERSION in encoders.encoder_version("clip-vit-l-14-336")
    with pytest.raises(ConfigError, match="clip-vit-b-32"):
        encoders.load_encoder("clip-huge")


def test_auto_device_falls_back_to_cpu():
    want = "cuda" if torch.cuda.is_available() else "cpu"
    assert encoders.resolve_device("auto").type == want
