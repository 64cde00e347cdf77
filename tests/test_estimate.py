"""Estimating a user's own photos: the whole chain on fresh synthfood photos the model never saw."""

from __future__ import annotations

import json
import math
import shutil

import numpy as np
import pandas as pd
import pytest
import torch
import trimesh
from PIL import Image

from realscale.errors import ConfigError, InputError
from realscale.estimate.answer import EstimateInputs, check_model_card, estimate_photo, photo_warnings, trained_on
from realscale.estimate.energy import energy, guess_weights, mixture_interval, with_guessed_food_intervals
from realscale.estimate.given import Reference, read_category, read_reference
from realscale.estimate.prepare import prepare_photo
from realscale.find.plates import write_plate_mask
from realscale.find.food import mask_box
from realscale.user_inputs import discover_inputs
from realscale.foods import load_foods
from realscale.references import GEOM_CUE_NAMES, load_references
from workflow_utils import REPO, dry_run_jobs, make_workdir, snakemake

FOODS = load_foods(REPO / "config" / "foods.csv")


def test_discover_photos_skips_masks_and_refuses_bad_names(tmp_path):
    for name in ("meal.jpg", "meal.mask.png", "meal.txt", "b.png"):
        (tmp_path / name).write_bytes(b"x")
    assert discover_inputs(str(tmp_path))[0] == {"b": str(tmp_path / "b.png"), "meal": str(tmp_path / "meal.jpg")}
    # a side photo of a photo's food is not estimated on its own; without its photo, it is one
    (tmp_path / "meal.side.jpg").write_bytes(b"x")
    (tmp_path / "lone.side.png").write_bytes(b"x")
    assert sorted(discover_inputs(str(tmp_path))[0]) == ["b", "lone.side", "meal"]
    assert discover_inputs(str(tmp_path))[1] == {"meal": str(tmp_path / "meal.side.jpg")}
    (tmp_path / "my lunch.png").write_bytes(b"x")
    with pytest.raises(ConfigError, match="my lunch"):
        discover_inputs(str(tmp_path))[0]


def test_not_an_image_is_named(tmp_path):
    bad = tmp_path / "lunch.jpg"
    bad.write_text("this is not a jpeg")
    with pytest.raises(InputError, match="lunch.jpg"):
        prepare_photo(str(bad), str(tmp_path / "out.png"))
    assert not (tmp_path / "out.png").exists()


def test_huge_photo_is_downscaled_with_a_note(tmp_path):
    big = tmp_path / "big.jpg"
    Image.new("RGB", (8000, 6000), (200, 120, 40)).save(big, quality=80)
    meta = prepare_photo(str(big), str(tmp_path / "out.png"), max_side=1024)
    assert "downscaled from 8000x6000" in meta["note"]
    assert max(Image.open(tmp_path / "out.png").size) == 1024


def test_unknown_category_keeps_volume_and_explains_kcal():
    known = energy(100.0, "apple", FOODS)
    assert known["kcal"] == pytest.approx(100.0 * FOODS["apple"].density_g_per_ml * FOODS["apple"].kcal_per_g)
    unknown = energy(100.0, "pizza", FOODS)
    assert unknown["kcal"] is None and "pizza" in unknown["kcal_reason"]


def test_guess_weights_share_the_probe_and_the_table():
    top = [{"category": "apple", "probability": 0.6}, {"category": "bread", "probability": 0.2}, {"category": "pizza", "probability": 0.2}]
    weights = guess_weights(top, FOODS, probe_share=0.75)
    rest = 0.25 / len(FOODS)
    # pizza is not in the table: the probe's share goes to the guesses that are, in proportion
    assert weights["apple"] == pytest.approx(rest + 0.75 * 0.75) and weights["bread"] == pytest.approx(rest + 0.75 * 0.25)
    assert weights["cheese"] == pytest.approx(rest) and sum(weights.values()) == pytest.approx(1.0)
    assert guess_weights([{"category": "pizza", "probability": 1.0}], FOODS) == pytest.approx({name: 1 / len(FOODS) for name in FOODS})


def test_mixture_interval_of_one_food_is_the_volume_interval_in_proportion():
    lo, hi = mixture_interval(100.0, 0.3, {"apple": 0.8}, {"apple": 1.0}, level=0.8)
    assert (lo, hi) == (pytest.approx(80.0 / math.exp(0.3), rel=1e-6), pytest.approx(80.0 * math.exp(0.3), rel=1e-6))
    # half an airy food and half a dense one: the 80% interval reaches into both
    lo, hi = mixture_interval(100.0, 0.1, {"bread": 0.27, "egg": 1.08}, {"bread": 0.5, "egg": 0.5}, level=0.8)
    assert lo < 27.0 and hi > 108.0
    # a food of no energy (its log would be -inf) takes the interval down to next to nothing, not to NaN
    lo, hi = mixture_interval(100.0, 0.1, {"water": 0.0, "egg": 1.08}, {"water": 0.5, "egg": 0.5}, level=0.8)
    assert 0 < lo < 1e-3 and hi == pytest.approx(108.0, rel=0.15)
    # an exact volume: the interval of the foods' masses alone, its ends between them
    lo, hi = mixture_interval(100.0, 0.0, {"bread": 0.27, "egg": 1.08}, {"bread": 0.5, "egg": 0.5}, level=0.8)
    assert lo == pytest.approx(27.0, rel=1e-3) and hi == pytest.approx(108.0, rel=1e-3)


def test_a_guessed_foods_intervals_span_the_foods_it_may_be():
    weights = guess_weights([{"category": "doughnut", "probability": 0.5}, {"category": "apple", "probability": 0.5}], FOODS)
    answer = {"volume_ml": 100.0, "interval_ml": [80.0, 125.0], "interval_level": 0.8, "food_weights": weights,
              **energy(100.0, "apple", FOODS)}
    out = with_guessed_food_intervals(answer, FOODS)
    assert out["mass_g"] == answer["mass_g"] and out["kcal"] == answer["kcal"]  # the number stays the guess's
    doughnut_mass, apple_mass = 100.0 * FOODS["doughnut"].density_g_per_ml, 100.0 * FOODS["apple"].density_g_per_ml
    assert out["mass_g_interval"][0] < doughnut_mass < apple_mass < out["mass_g_interval"][1]
    apple_kcal = answer["kcal"]
    doughnut_kcal = doughnut_mass * FOODS["doughnut"].kcal_per_g
    assert out["kcal_interval"][0] < apple_kcal and out["kcal_interval"][1] > doughnut_kcal
    assert "mixture" in out["energy_basis"]
    # no category (the probe was unsure): the intervals of its guesses' mixture, and no number
    unknown = with_guessed_food_intervals({**answer, **energy(100.0, "", FOODS), "food_weights": weights}, FOODS)
    assert unknown["mass_g"] is None and unknown["kcal"] is None and unknown["energy_basis"].startswith("no category")
    assert unknown["mass_g_interval"][0] < doughnut_mass < apple_mass < unknown["mass_g_interval"][1]
    # without food_weights (a food typed in) the answer is left as with_interval made it
    assert with_guessed_food_intervals({**answer, "food_weights": None}, FOODS) == {**answer, "food_weights": None}


def test_category_file(tmp_path):
    (tmp_path / "a.txt").write_text("Apple\n")
    assert read_category(str(tmp_path / "a.txt"), "") == "apple"
    assert read_category(None, "egg") == "egg"


def test_mismatched_model_is_refused(tmp_path):
    card = tmp_path / "model.json"
    render = {"elevations_deg": [-45, 0, 45], "views": 12, "resolution": 128, "samples": 8, "background": 0.5}
    card.write_text(json.dumps({"method": "pairwise", "encoder": "efficientnet-lite0", "feature_version": "v",
                                "recon": "silhouette", "render": render}))
    ok = {"encoder": "efficientnet-lite0", "feature_version": "v", "recon": "silhouette"}
    check_model_card(str(card), ok, render)
    with pytest.raises(ConfigError, match="encoder"):
        check_model_card(str(card), {**ok, "encoder": "clip-vit-l-14-336"}, render)
    with pytest.raises(ConfigError, match="render.views"):
        check_model_card(str(card), ok, {**render, "views": 75})
    # A card from before render.colour was recorded holds a grey-render model.
    check_model_card(str(card), ok, {**render, "colour": "grey"})
    with pytest.raises(ConfigError, match="render.colour = 'grey' but this run renders with 'mesh'"):
        check_model_card(str(card), ok, {**render, "colour": "mesh"})
    with pytest.raises(ConfigError, match="needs a 'pairwise_geom' one"):
        check_model_card(str(card), ok, render, "pairwise_geom")


def test_reference_file_names_a_known_object_and_its_box(tmp_path):
    references = load_references(REPO / "config" / "reference_objects.csv")
    ref = tmp_path / "lunch.ref.txt"
    ref.write_text("coin_cny_1yuan 100,40,160,100\n")
    # The photo was prepared at half its size: the box follows.
    found = read_reference(str(ref), references, (1600, 1200), (800, 600))
    assert found == Reference(name="coin_cny_1yuan", box="50,20,80,50", size_m=0.025)
    assert read_reference(None, references, (1, 1), (1, 1)) is None
    for text, message in (("coin_cny_1yuan", "write '<object> x0,y0,x1,y1'"), ("doubloon 1,2,3,4", "'doubloon' is not a known"),
                          ("coin_eur_1 9,9,3,4", str(ref))):
        ref.write_text(text)
        with pytest.raises(InputError, match=message):
            read_reference(str(ref), references, (10, 10), (10, 10))


def test_plate_mask_of_a_photo_with_and_without_a_plate(tmp_path):
    height, width = 240, 320
    yy, xx = np.mgrid[:height, :width]
    table = np.zeros((height, width, 3), np.uint8) + np.array([120, 80, 40], np.uint8)  # brown wood
    plate = ((xx - 160) / 110.0) ** 2 + ((yy - 120) / 80.0) ** 2 <= 1.0
    photo = table.copy()
    photo[plate] = (235, 235, 230)
    food = ((xx - 160) / 30.0) ** 2 + ((yy - 115) / 25.0) ** 2 <= 1.0
    photo[food] = (200, 40, 30)
    Image.fromarray(photo).save(tmp_path / "with.png")
    Image.fromarray(table).save(tmp_path / "without.png")
    assert write_plate_mask(str(tmp_path / "with.png"), str(tmp_path / "with_plate.png"), None)["found"]
    found = np.asarray(Image.open(tmp_path / "with_plate.png")) > 0
    assert (found & plate).sum() > 0.8 * plate.sum() and (found & ~plate).sum() < 0.1 * plate.sum()
    assert not write_plate_mask(str(tmp_path / "without.png"), str(tmp_path / "without_plate.png"), None)["found"]
    assert not np.asarray(Image.open(tmp_path / "without_plate.png")).any()


def test_estimate_photo_scales_the_reconstruction_and_answers(tmp_path):
    from realscale.scale_model import ScaleMLP, ScaleModel, input_dim, save_model

    dim, views = 8, 4
    # Bounds this tight make the untrained net predict v_hat = 50 mL per canonical unit^3.
    net = ScaleMLP(input_dim("pairwise", dim), (16, 8), math.log(50.0), math.log(50.0) + 1e-6)
    save_model(ScaleModel(net=net, method="pairwise", feat_dim=dim, geom_dim=0), tmp_path / "model.pt")
    rng = np.random.default_rng(0)
    np.save(tmp_path / "photo.npy", rng.normal(size=dim).astype(np.float32))
    np.save(tmp_path / "renders.npy", rng.normal(size=(views, dim)).astype(np.float32))
    sphere = trimesh.creation.icosphere(subdivisions=3)
    sphere.export(tmp_path / "canonical.ply")
    (tmp_path / "recon.json").write_text(json.dumps({"V_recon": float(sphere.volume), "backend": "silhouette"}))
    (tmp_path / "meta.json").write_text(json.dumps({"source": "lunch.jpg", "note": ""}))
    inputs = EstimateInputs(
        model=str(tmp_path / "model.pt"),
        photo_feature=str(tmp_path / "photo.npy"),
        render_feature=str(tmp_path / "renders.npy"),
        mesh=str(tmp_path / "canonical.ply"),
        sidecar=str(tmp_path / "recon.json"),
        meta=str(tmp_path / "meta.json"),
    )
    card = {"method": "pairwise", "encoder": "efficientnet-lite0", "info": {"epochs": 1}}
    answer = estimate_photo(
        "lunch", inputs, card, "apple", FOODS, np.arange(views), str(tmp_path / "lunch.json"),
        str(tmp_path / "lunch.glb"), log=lambda *_: None, plausibility=False,
    )
    assert answer == json.loads((tmp_path / "lunch.json").read_text())
    assert answer["volume_source"] == "model" and answer["model_volume_ml"] == answer["volume_ml"]
    assert answer["v_hat"] == pytest.approx(50.0, rel=1e-5)
    assert answer["volume_ml"] == pytest.approx(50.0 * sphere.volume, rel=1e-5)
    assert answer["mesh_volume_ml"] == pytest.approx(answer["volume_ml"], rel=1e-4)
    assert answer["kcal"] == pytest.approx(energy(answer["volume_ml"], "apple", FOODS)["kcal"])
    assert answer["photo"] == {"source": "lunch.jpg", "note": ""} and answer["reconstruction"] == "silhouette"
    assert answer["model"] == {"path": inputs.model, "method": "pairwise", "encoder": "efficientnet-lite0"}
    # No photo was given to search for a plate, and the card predates training_data.
    assert answer["plate_found"] is False and answer["confident"] is False
    assert len(answer["warnings"]) == 1 and "no plate or reference object" in answer["warnings"][0]
    assert answer["trained_on"].startswith("unknown")


def test_a_photo_with_nothing_of_known_size_gets_its_category_typical_portion(tmp_path):
    from realscale.plausible import volume_range_ml
    from realscale.scale_model import ScaleMLP, ScaleModel, input_dim, save_model

    dim, views = 8, 4
    net = ScaleMLP(input_dim("pairwise", dim), (16, 8), math.log(50.0), math.log(50.0) + 1e-6)  # v_hat = 50
    save_model(ScaleModel(net=net, method="pairwise", feat_dim=dim, geom_dim=0), tmp_path / "model.pt")
    np.save(tmp_path / "photo.npy", np.zeros(dim, np.float32))
    np.save(tmp_path / "renders.npy", np.zeros((views, dim), np.float32))
    sphere = trimesh.creation.icosphere(subdivisions=3)
    sphere.export(tmp_path / "canonical.ply")
    (tmp_path / "recon.json").write_text(json.dumps({"V_recon": float(sphere.volume), "backend": "silhouette"}))
    (tmp_path / "meta.json").write_text(json.dumps({"source": "snack.jpg", "note": ""}))
    inputs = EstimateInputs(
        model=str(tmp_path / "model.pt"), photo_feature=str(tmp_path / "photo.npy"),
        render_feature=str(tmp_path / "renders.npy"), mesh=str(tmp_path / "canonical.ply"),
        sidecar=str(tmp_path / "recon.json"), meta=str(tmp_path / "meta.json"),
    )
    card = {"method": "pairwise", "encoder": "efficientnet-lite0"}

    def answer(category, reference=None, mask_problems=(), guessed=False, model_card=card):
        return estimate_photo("snack", inputs, model_card, category, FOODS, np.arange(views), str(tmp_path / "snack.json"),
                              str(tmp_path / "snack.glb"), log=lambda *_: None, reference=reference,
                              mask_problems=mask_problems, category_guessed=guessed)

    low, typical, high = volume_range_ml(FOODS["apple"])
    assert low < typical < high
    bare = answer("apple")  # no plate, no reference object
    assert bare["volume_ml"] == pytest.approx(typical) and bare["volume_source"] == "typical portion"
    assert bare["model_volume_ml"] == pytest.approx(50.0 * sphere.volume, rel=1e-5) and not bare["confident"]
    assert bare["mesh_volume_ml"] == pytest.approx(typical, rel=1e-3)  # the mesh follows the answer
    assert bare["kcal"] == pytest.approx(energy(typical, "apple", FOODS)["kcal"])
    assert any("typical apple" in w for w in bare["warnings"])
    # With a coin the model's number stands, unless it is outside the category's plausible range.
    coin = Reference(name="coin_cny_1yuan", box="10,10,30,30", size_m=0.025)
    model_ml = 50.0 * sphere.volume
    spec = FOODS["litchi"] if model_ml > volume_range_ml(FOODS["litchi"])[2] else FOODS["apple"]
    clipped = answer(spec.category, coin)
    assert clipped["volume_source"] == "plausible range" and not clipped["confident"]
    assert clipped["volume_ml"] == pytest.approx(volume_range_ml(spec)[2])
    # A mask that failed its checks (a gap between fingers) gives the typical portion, coin or not.
    ragged = answer("apple", coin, mask_problems=["solidity 0.41 < 0.7"])
    assert ragged["volume_source"] == "typical portion" and ragged["volume_ml"] == pytest.approx(typical)
    assert any("mask fails its checks" in w for w in ragged["warnings"]) and not ragged["confident"]
    # A category guessed by a probe of rendered foods is no ground for its range: the number stands.
    rendered = {**card, "training_data": SUMMARY}
    guess = answer(spec.category, coin, guessed=True, model_card=rendered)
    assert guess["volume_source"] == "model" and guess["volume_ml"] == pytest.approx(model_ml, rel=1e-5)
    assert any("is a guess" in w for w in guess["warnings"]) and not guess["confident"]
    # such a guess names the foods whose masses its intervals span (energy.guess_weights)
    assert guess["food_weights"][spec.category] == pytest.approx(max(guess["food_weights"].values()))
    assert sum(guess["food_weights"].values()) == pytest.approx(1.0, abs=1e-3) and set(guess["food_weights"]) == set(FOODS)
    real = {**card, "training_data": {**SUMMARY, "datasets": ["ecustfd"]}}
    trusted = answer(spec.category, coin, guessed=True, model_card=real)
    assert trusted["volume_source"] == "plausible range" and trusted["food_weights"] is None
    assert clipped["food_weights"] is None  # a category typed in
    unknown = answer("", coin)  # no category: nothing to check against
    assert unknown["food_weights"] is None  # nor any guess to weigh
    unsure = estimate_photo("snack", inputs, card, "", FOODS, np.arange(views), str(tmp_path / "snack.json"), str(tmp_path / "snack.glb"),
                            log=lambda *_: None, reference=coin, category_top=[{"category": "bread", "probability": 0.3}])
    assert unsure["mass_g"] is None and unsure["food_weights"]["bread"] == pytest.approx(max(unsure["food_weights"].values()))
    assert unknown["volume_source"] == "model" and unknown["volume_ml"] == pytest.approx(model_ml, rel=1e-5)


SUMMARY = {"datasets": ["synthfood"], "items": 84, "photos": 252, "categories": ["apple", "cheese"],
           "views": {"oblique": 252}, "share_with_reference_object": 0.0, "reference_objects": []}


def test_warnings_say_when_a_photo_is_outside_the_training_data():
    assert photo_warnings(SUMMARY, "apple", plate_found=True, has_reference=False) == []
    unseen = photo_warnings(SUMMARY, "mango", plate_found=True, has_reference=False)
    assert len(unseen) == 1 and "'mango'" in unseen[0] and "apple, cheese" in unseen[0]
    no_scale = photo_warnings(SUMMARY, "apple", plate_found=False, has_reference=False)
    assert len(no_scale) == 1 and "no plate or reference object" in no_scale[0]
    assert photo_warnings(SUMMARY, "apple", plate_found=False, has_reference=True) == []
    # a guessed category: a warning where the probe saw only rendered foods, none where it saw real ones
    guessed = photo_warnings(SUMMARY, "apple", plate_found=True, has_reference=False, category_guessed=True)
    assert len(guessed) == 1 and "'apple', is a guess" in guessed[0] and "<name>.txt" in guessed[0]
    real = {**SUMMARY, "datasets": ["ecustfd"]}
    assert photo_warnings(real, "apple", plate_found=True, has_reference=False, category_guessed=True) == []
    assert trained_on(SUMMARY) == "synthfood (procedural foods photographed by Blender): 84 items, 252 photos, 2 categories"


@pytest.mark.slow
def test_estimates_of_fresh_photos(tmp_path):
    from realscale.layout import ItemFiles
    from realscale.synthfood.generate import PhotoShoot, generate_item

    workdir = make_workdir(tmp_path / "wf", {"evaluate": {"extra_recons": []}})
    inputs = workdir / "inputs"
    photo_cfg = {"resolution": 160, "samples": 4, "denoise": True, "distance_m": [0.2, 0.45],
                 "elevation_deg": [30, 75], "plate_diameter_m": [0.18, 0.3], "cutlery": True}
    truth = {}
    for name, category in (("lunch_apple", "apple"), ("snack_cheese", "cheese")):
        meta = generate_item(
            name, category, str(REPO / "config/foods.csv"), 99, PhotoShoot(["f00"], photo_cfg),
            ItemFiles(str(tmp_path / f"{name}.json"), [str(inputs / f"{name}.png")], [str(tmp_path / f"{name}.mask.png")],
                      [str(tmp_path / f"{name}.plate.png")], mesh=str(tmp_path / f"{name}.ply")),
            log=lambda *_: None,
        )
        truth[name] = meta["volume_ml"]
    # The cheese comes with its mask and no category (kcal left empty). The lunch shows the apple
    # beside a copy of the cheese: two foods, whose boxes and categories are given one per line,
    # each segmented by GrabCut in its box and estimated on its own.
    shutil.copy(tmp_path / "snack_cheese.mask.png", inputs / "snack_cheese.mask.png")
    apple, cheese = (np.asarray(Image.open(inputs / f"{n}.png").convert("RGB")) for n in ("lunch_apple", "snack_cheese"))
    Image.fromarray(np.concatenate([apple, cheese], axis=1)).save(inputs / "lunch_apple.png")
    boxes = [mask_box(np.asarray(Image.open(tmp_path / f"{n}.mask.png")) > 127) for n in ("lunch_apple", "snack_cheese")]
    boxes[1] = (boxes[1][0] + apple.shape[1], boxes[1][1], boxes[1][2] + apple.shape[1], boxes[1][3])
    (inputs / "lunch_apple.box.txt").write_text("".join(",".join(str(round(v)) for v in box) + "\n" for box in boxes))
    (inputs / "lunch_apple.txt").write_text("apple\ncheese\n")
    (inputs / "lunch_apple.ref.txt").write_text("coin_cny_1yuan 10,10,30,30\n")  # blended with coin_prior
    truth["lunch_apple~2"] = truth["snack_cheese"]
    # a side photo of the cheese joins it as a second view (here the same shot)
    shutil.copy(inputs / "snack_cheese.png", inputs / "snack_cheese.side.png")

    snakemake(workdir, "-j2", "estimates/all.csv")
    table = pd.read_csv(workdir / "estimates/all.csv")
    assert sorted(table.name) == sorted(truth)  # one row per food
    assert table.set_index("name").loc[["lunch_apple", "lunch_apple~2"], "photo"].tolist() == ["lunch_apple"] * 2
    assert table.set_index("name").food.to_dict() == {"lunch_apple": 1, "lunch_apple~2": 2, "snack_cheese": 1}
    for name in truth:
        answer = json.loads((workdir / f"estimates/{name}.json").read_text())
        assert answer["volume_ml"] > 0 and answer["volume_ml_std_over_views"] >= 0
        assert answer["model"]["encoder"] == "efficientnet-lite0" and answer["reconstruction"] == "silhouette"
        mesh = trimesh.load(workdir / f"estimates/{name}.glb", force="mesh")
        assert abs(mesh.volume) * 1e6 == pytest.approx(answer["volume_ml"], rel=0.005)
        with Image.open(workdir / f"estimates/{name}.png") as figure:
            figure.verify()
    apple = json.loads((workdir / "estimates/lunch_apple.json").read_text())
    # The estimates' own model: trained with estimate.train's settings over train's.
    own = "results/models/efficientnet-lite0/silhouette/for_estimates/pairwise_geom"
    assert apple["model"]["path"] == f"{own}/model.pt"
    card = json.loads((workdir / own / "model.json").read_text())
    assert card["train"]["feature_noise"] == 2.0 and "plate_major_frac" not in card["train"]["cues"]
    assert card["train"]["epochs"] == 3  # the rest from train (the tiny config's)
    assert not (workdir / "results/models/efficientnet-lite0/silhouette/pairwise_geom").exists()
    assert apple["reference_correction"] == "category"
    # the table's mass and kcal interval are the answer's
    row = table.set_index("name").loc["lunch_apple"]
    assert row.mass_g == pytest.approx(apple["mass_g"]) and [row.kcal_lo, row.kcal_hi] == pytest.approx(apple["kcal_interval"])
    # the view read from the plate, where the photo shows one, in the answer and the table
    view = table.set_index("name").view.fillna("")["lunch_apple"]
    assert "view" in apple and (apple["view"] or {}).get("view", "") == view
    assert apple["trained_on"].startswith("synthfood (procedural foods photographed by Blender)")
    assert apple["model"]["training_data"]["categories"] == ["apple", "cheese"]
    assert apple["confident"] == (not apple["warnings"])
    # each answer has an 80% interval, calibrated on the estimates' own model's held-out photos
    calibration = json.loads((workdir / "results/intervals/efficientnet-lite0/silhouette/for_estimates/pairwise_geom_coin.json").read_text())
    # estimate.train_items all: every item of the tiny run (4, both splits) is a held-out photo,
    # just enough for an 80% interval, and one this barely trained model's errors make wide
    assert calibration["model"]["all"]["photos"] == 4 and calibration["model"]["all"]["log_q"] > 0
    low, high = apple["interval_ml"]
    assert 0 < low < high and apple["interval_level"] == 0.8 and "4 photos" in apple["interval_basis"]
    assert not apple["confident"] and any("interval" in w for w in apple["warnings"])
    cheese = json.loads((workdir / "estimates/snack_cheese.json").read_text())
    # the default method blends where a coin is given, from coin_prior fitted on the training photos
    assert apple["method"] == cheese["method"] == "pairwise_geom_coin"
    assert apple["model_volume_ml"] == pytest.approx(math.sqrt(apple["parts"]["pairwise_geom"] * apple["parts"]["coin_prior"]))
    # the answer is the model's, or the plausible range's end (this tiny model is barely trained)
    assert apple["volume_ml"] == pytest.approx(apple["model_volume_ml"]) or apple["volume_source"] == "plausible range"
    # the apple's side files are used as given; the cheese's coin and category are sought
    assert apple["reference_object"]["source"] == "given" and apple["category_found"]["source"] == "given"
    assert cheese["category_found"]["source"] in ("found", "unknown")
    assert sorted(g["category"] for g in cheese["category_found"]["top"]) == ["apple", "cheese"]
    if cheese["category_found"]["source"] == "found":  # a guess of a probe of rendered foods: its mass spans the table's foods
        assert set(cheese["food_weights"]) == set(FOODS) and "mixture" in cheese["energy_basis"]
        lo, hi = cheese["mass_g_interval"]
        densities = [spec.density_g_per_ml for spec in FOODS.values()]
        assert lo <= cheese["mass_g"] <= hi  # it holds the guess's own mass, within the lightest and the heaviest food's
        assert cheese["interval_ml"][0] * min(densities) - 0.1 <= lo and hi <= cheese["interval_ml"][1] * max(densities) + 0.1
    assert apple["food_weights"] is None  # typed in
    coin_finder = json.loads((workdir / "results/models/find/coins.json").read_text())
    if coin_finder["model"] is None:  # 96 px training photos: their coins are too small to propose
        assert "training photos" in coin_finder["reason"] and cheese["reference_object"] is None
    if cheese["reference_object"] is None:  # the generated photo shows no coin
        assert cheese["parts"]["coin_prior"] is None and cheese["model_volume_ml"] == pytest.approx(cheese["parts"]["pairwise_geom"])
    else:
        assert cheese["reference_object"]["source"] == "found"
    assert json.loads((workdir / "results/models/reference/coin_prior.json").read_text())["training_photos"] >= 1
    # the tiny config's photos show no card: the card finder says so, and no card is sought
    card_finder = json.loads((workdir / "results/models/find/cards.json").read_text())
    assert card_finder["model"] is None and "0 show one" in card_finder["reason"]
    assert json.loads((workdir / "estimates/work/snack_cheese/cards.json").read_text())["cards"] == []
    assert apple["kcal"] > 0 and apple["food"]["category"] == "apple"
    # the lunch's first food lists both, and the second is the cheese in the second box
    second = json.loads((workdir / "estimates/lunch_apple~2.json").read_text())
    assert second["category"] == "cheese" and second["category_found"]["source"] == "given"
    assert second["food_found"]["box"] == list(boxes[1]) and second["food_found"]["index"] == 2
    assert [f["name"] for f in apple["foods"]] == ["lunch_apple", "lunch_apple~2"]
    assert apple["foods"][1]["volume_ml"] == second["volume_ml"]
    assert apple["total"]["volume_ml"] == pytest.approx(apple["volume_ml"] + second["volume_ml"], abs=0.2)
    assert "foods" not in second and "foods" not in cheese
    assert (cheese["kcal"] is None) == (cheese["category"] == "") and (cheese["kcal"] is not None or cheese["kcal_reason"])
    # the side photo had its own chain; the tiny run's items have one photo each, so coin_fill
    # is the meshes' fill alone, and with no coin found in either photo the side photo is not used
    assert (workdir / "estimates/work/snack_cheese.side/mask.png").is_file()
    fill_fit = json.loads((workdir / "results/models/reference/coin_fill.json").read_text())
    assert fill_fit["photo_factor"] == 1.0 and fill_fit["training_items"] == 0 and fill_fit["fills"]["cheese"] > 0.9
    assert cheese["side_photo"]["used"] is False and cheese["method"] == "pairwise_geom_coin"
    if cheese["side_photo"]["reference_object"] is None:
        assert any("side photo is not used: no coin in the" in w for w in cheese["warnings"])
    # photos already estimated are not redone
    rerun = snakemake(workdir, "-n", "estimates/all.csv")
    assert "Nothing to be done" in rerun.stdout + rerun.stderr


def test_estimates_plan_their_own_models_or_the_main_jobs_and_a_side_photos_chain(tmp_path):
    def planned(name: str, estimate: dict, photos=("lunch",)) -> dict[str, int]:
        workdir = make_workdir(tmp_path / name, {"evaluate": {"extra_recons": []}, "estimate": estimate})
        (workdir / "inputs").mkdir(exist_ok=True)
        for photo in photos:
            Image.fromarray(np.full((64, 64, 3), 128, np.uint8)).save(workdir / f"inputs/{photo}.png")
        return dry_run_jobs(workdir, "estimates/lunch.json")

    main = planned("main", {"own_model": False})
    assert "train_for_estimates" not in main and main["train"] == 1
    own = planned("own", {"two_photo": {"method": "pairwise_two_view_coin"}}, photos=("lunch", "lunch.side"))
    assert "train" not in own
    # the side photo is prepared, segmented and searched for a coin, but not reconstructed
    assert own["estimate_prepare"] == 2 and own["estimate_segment"] == 2 and own["estimate_find"] == 2
    assert own["estimate_reconstruct"] == 1 and own["two_photo_fit"] == 1
    # pairwise_geom and pairwise_two_view for estimates, each with its interval from its blend's CV
    assert own["train_for_estimates"] == 2 and own["cross_validate_for_estimates"] == 2
    assert own["cross_validate_blend_for_estimates"] == 2 and own["calibrate_interval"] == 2


GEOM_VIEWS = 4


def _geometric_model_inputs(tmp_path, seed: int = 0, reference_fit: str = "") -> EstimateInputs:
    """A small random pairwise_geom model and one photo's files: a 40 x 50 px food mask, no plate."""
    from realscale.scale_model import ScaleMLP, ScaleModel, input_dim, save_model

    dim, n_cues = 8, len(GEOM_CUE_NAMES)
    torch.manual_seed(seed)
    net = ScaleMLP(input_dim("pairwise_geom", dim), (16, 8), 0.0, 10.0, geom_dim=n_cues)
    save_model(ScaleModel(net=net, method="pairwise_geom", feat_dim=dim, geom_dim=n_cues), tmp_path / "model.pt")
    rng = np.random.default_rng(seed)
    np.save(tmp_path / "photo.npy", rng.normal(size=dim).astype(np.float32))
    np.save(tmp_path / "renders.npy", rng.normal(size=(GEOM_VIEWS, dim)).astype(np.float32))
    trimesh.creation.icosphere(subdivisions=2).export(tmp_path / "canonical.ply")
    (tmp_path / "recon.json").write_text(json.dumps({"V_recon": 4.0, "backend": "silhouette"}))
    (tmp_path / "meta.json").write_text(json.dumps({"source": "lunch.jpg", "note": ""}))
    mask = np.zeros((120, 160), np.uint8)
    mask[40:80, 60:110] = 255
    Image.fromarray(mask).save(tmp_path / "mask.png")
    Image.fromarray(np.zeros_like(mask)).save(tmp_path / "no_plate.png")
    return EstimateInputs(
        model=str(tmp_path / "model.pt"), photo_feature=str(tmp_path / "photo.npy"),
        render_feature=str(tmp_path / "renders.npy"), mesh=str(tmp_path / "canonical.ply"),
        sidecar=str(tmp_path / "recon.json"), meta=str(tmp_path / "meta.json"),
        mask=str(tmp_path / "mask.png"), plate_mask=str(tmp_path / "no_plate.png"), reference_fit=reference_fit,
    )


def test_a_geometric_model_reads_the_coin_and_the_plate_of_the_photo(tmp_path):
    from realscale.references import geom_cues

    views = GEOM_VIEWS
    inputs = _geometric_model_inputs(tmp_path)
    card = {"method": "pairwise_geom", "encoder": "efficientnet-lite0"}
    coin = Reference(name="coin_cny_1yuan", box="10,10,30,30", size_m=0.025)

    def answer(reference):
        return estimate_photo("lunch", inputs, card, "apple", FOODS, np.arange(views), str(tmp_path / "lunch.json"),
                              str(tmp_path / "lunch.glb"), log=lambda *_: None, reference=reference)

    with_coin, without = answer(coin), answer(None)
    assert with_coin["volume_ml"] != pytest.approx(without["volume_ml"])  # the coin's cues reach the model
    assert with_coin["reference_object"] == {"name": "coin_cny_1yuan", "box": "10,10,30,30", "size_m": 0.025}
    assert with_coin["confident"] and not with_coin["warnings"]
    assert not without["confident"] and "no plate or reference object" in without["warnings"][0]
    # The cues are those the training photos' cues were computed with.
    cues = geom_cues(inputs.mask, None, coin.box, coin.size_m)
    assert cues[GEOM_CUE_NAMES.index("has_ref")] == 1.0
    from realscale.scale_model import PairData, load_model, predict_scale

    model = load_model(inputs.model)
    data = PairData(np.load(inputs.photo_feature)[None], np.load(inputs.render_feature)[None], np.zeros(1, np.int64),
                    np.full(1, np.nan, np.float32), geom=cues[None])
    assert with_coin["v_hat"] == pytest.approx(float(predict_scale(model, data, [0], np.arange(views))[0][0]))


def test_a_blend_averages_the_model_with_the_coin_prior_where_the_photo_shows_a_coin(tmp_path):
    from realscale.priors import CategoryPriors, ReferencePriors

    # apple photos needed twice their coin-scaled area^1.5 (log 2) over all views, e^5 times seen from above
    fit = ReferencePriors({"apple|top": 5.0}, {"apple": math.log(2.0)}, 0.0, CategoryPriors({"apple": 150.0}, 150.0))
    (tmp_path / "coin_prior.json").write_text(json.dumps({"method": "coin_prior", "priors": fit.to_dict()}))
    inputs = _geometric_model_inputs(tmp_path, seed=1, reference_fit=str(tmp_path / "coin_prior.json"))
    views = GEOM_VIEWS
    card = {"method": "pairwise_geom", "encoder": "efficientnet-lite0"}
    coin = Reference(name="coin_cny_1yuan", box="10,10,30,30", size_m=0.025)  # 20 px across: 1.25 mm/px

    def answer(reference, blend, guessed=False, model_card=card, view=""):
        return estimate_photo("lunch", inputs, model_card, "apple", FOODS, np.arange(views), str(tmp_path / "lunch.json"),
                              str(tmp_path / "lunch.glb"), log=lambda *_: None, reference=reference, blend=blend,
                              category_guessed=guessed, view=view)

    learned = answer(coin, None)
    blended = answer(coin, "pairwise_geom_coin")
    area_m2 = 2000 * 0.00125**2
    v_coin = 2.0 * area_m2**1.5 * 1e6
    assert blended["parts"]["pairwise_geom"] == pytest.approx(learned["volume_ml"])
    assert blended["parts"]["coin_prior"] == pytest.approx(v_coin, rel=1e-5)
    assert blended["volume_ml"] == pytest.approx(math.sqrt(learned["volume_ml"] * v_coin), rel=1e-5)
    assert blended["method"] == "pairwise_geom_coin" and learned["method"] == "pairwise_geom"
    # the real-scale mesh is scaled to the blended volume
    assert blended["mesh_volume_ml"] / learned["mesh_volume_ml"] == pytest.approx(v_coin**0.5 / learned["volume_ml"] ** 0.5, rel=1e-4)
    # A photo seen from above (its plate's ellipse) takes the top photos' correction, e^5 where it was 2;
    # a view that no training photo of the category shows, the category's over all views.
    top = answer(coin, "pairwise_geom_coin", view="top")
    assert top["parts"]["coin_prior"] == pytest.approx(math.exp(5.0) * area_m2**1.5 * 1e6, rel=1e-5)
    assert answer(coin, "pairwise_geom_coin", view="side")["volume_ml"] == pytest.approx(blended["volume_ml"])
    # Without a coin there is nothing to blend with: the model's volume alone.
    alone = answer(None, "pairwise_geom_coin")
    assert alone["parts"]["coin_prior"] is None
    assert alone["volume_ml"] == pytest.approx(answer(None, None)["volume_ml"])
    # A category guessed by a probe of rendered foods takes the correction of all foods (here 1), not its own.
    rendered = {**card, "training_data": SUMMARY}
    guessed = answer(coin, "pairwise_geom_coin", guessed=True, model_card=rendered)
    v_any = area_m2**1.5 * 1e6
    assert guessed["parts"] == {"pairwise_geom": pytest.approx(learned["volume_ml"]), "coin_prior": pytest.approx(v_any, rel=1e-5)}
    assert guessed["volume_ml"] == pytest.approx(math.sqrt(learned["volume_ml"] * v_any), rel=1e-5)
    assert guessed["reference_correction"] == "all foods"
    # a guess of a probe that saw real photos is trusted, and so is a category typed in
    real = {**card, "training_data": {**SUMMARY, "datasets": ["ecustfd"]}}
    assert answer(coin, "pairwise_geom_coin", guessed=True, model_card=real)["volume_ml"] == pytest.approx(blended["volume_ml"])
    assert answer(coin, "pairwise_geom_coin", model_card=rendered)["volume_ml"] == pytest.approx(blended["volume_ml"])


def test_without_a_coin_the_blend_takes_the_foods_share_of_its_plate_seen_from_above(tmp_path):
    from dataclasses import replace

    from realscale.priors import CategoryPriors, ReferencePriors

    # a food that fills its whole plate is 2 L seen from above (log 2000), 1 L at an angle
    fit = ReferencePriors({"apple|top": math.log(2000.0), "apple|oblique": math.log(1000.0)}, {"apple": math.log(1500.0)},
                          0.0, CategoryPriors({"apple": 150.0}, 150.0))
    (tmp_path / "plate_share.json").write_text(json.dumps({"method": "plate_share", "priors": fit.to_dict(), "training_photos": 30}))
    inputs = _geometric_model_inputs(tmp_path, seed=1)
    import cv2

    plate = cv2.circle(np.zeros((120, 160), np.uint8), (85, 60), 55, 255, -1)  # around the 40 x 50 px food
    Image.fromarray(plate).save(tmp_path / "plate.png")
    share = 2000 / (plate > 0).sum()
    (tmp_path / "coin_prior.json").write_text(json.dumps({"method": "coin_prior", "priors": fit.to_dict()}))
    inputs = replace(inputs, plate_mask=str(tmp_path / "plate.png"), plate_fit=str(tmp_path / "plate_share.json"),
                     reference_fit=str(tmp_path / "coin_prior.json"))
    card = {"method": "pairwise_geom", "encoder": "efficientnet-lite0"}
    coin = Reference(name="coin_cny_1yuan", box="10,10,30,30", size_m=0.025)

    def answer(reference, view, files=inputs):
        return estimate_photo("lunch", files, card, "apple", FOODS, np.arange(GEOM_VIEWS), str(tmp_path / "lunch.json"),
                              str(tmp_path / "lunch.glb"), log=lambda *_: None, reference=reference,
                              blend="pairwise_geom_coin", view=view)

    top = answer(None, "top")
    v_plate = 2000.0 * share**1.5
    assert top["parts"]["plate_share"] == pytest.approx(v_plate, rel=1e-6)
    assert top["volume_ml"] == pytest.approx(math.sqrt(top["parts"]["pairwise_geom"] * v_plate), rel=1e-6)
    assert any("half of the size comes from the plate" in w for w in top["warnings"]) and not top["confident"]
    # a coin, a plate at an angle or from the side, or no fit: the part is not used
    assert answer(coin, "top")["parts"]["plate_share"] is None
    for view in ("oblique", "side", ""):
        other = answer(None, view)
        assert other["parts"]["plate_share"] is None, view
        assert not any("comes from the plate" in w for w in other["warnings"])
        assert other["model_volume_ml"] == pytest.approx(other["parts"]["pairwise_geom"])
    assert "plate_share" not in answer(None, "top", replace(inputs, plate_fit=""))["parts"]
    # a fit whose training photos showed no plate from above gives no part
    (tmp_path / "empty.json").write_text(json.dumps({"method": "plate_share", "priors": fit.to_dict(), "training_photos": 0}))
    assert answer(None, "top", replace(inputs, plate_fit=str(tmp_path / "empty.json")))["parts"]["plate_share"] is None


def test_a_two_view_model_reads_both_photos_cues_and_its_categorys_prior(tmp_path):
    from realscale.cues import with_prior_cue
    from realscale.estimate.answer import learned_volume
    from realscale.extents import TWO_VIEW_CUE_NAMES
    from realscale.priors import CategoryPriors
    from realscale.references import geom_cues
    from realscale.scale_model import PairData, ScaleMLP, ScaleModel, input_dim, load_model, predict_scale, save_model
    from realscale.two_view import TwoViewAnswer

    inputs = _geometric_model_inputs(tmp_path)
    n_cues = len(GEOM_CUE_NAMES) + len(TWO_VIEW_CUE_NAMES) + 1  # the photo's, its item's, log V_prior
    torch.manual_seed(2)
    net = ScaleMLP(input_dim("pairwise_two_view", 8), (16, 8), -2.0, 2.0, geom_dim=n_cues)
    priors = CategoryPriors({"apple": 150.0, "pear": 300.0}, 200.0)
    save_model(ScaleModel(net=net, method="pairwise_two_view", feat_dim=8, geom_dim=n_cues, priors=priors), tmp_path / "two.pt")
    two = EstimateInputs(**{**inputs.__dict__, "model": str(tmp_path / "two.pt")})
    coin = Reference(name="coin_cny_1yuan", box="10,10,30,30", size_m=0.025)
    cues = np.linspace(0.5, 1.5, len(TWO_VIEW_CUE_NAMES)).astype(np.float32)
    apple = learned_volume(two, coin, np.arange(GEOM_VIEWS), "apple", cues)
    # by hand: the photo's cues, then its item's, then log V_prior; the volume is v_hat x V_prior
    geom = np.hstack([geom_cues(two.mask, None, coin.box, coin.size_m), cues])[None]
    data = PairData(np.load(two.photo_feature)[None], np.load(two.render_feature)[None], np.zeros(1, np.int64),
                    np.full(1, np.nan, np.float32), geom=geom)
    v_hat = predict_scale(load_model(two.model), with_prior_cue(data, [150.0]), [0], np.arange(GEOM_VIEWS))[0][0]
    assert apple == pytest.approx(float(v_hat) * 150.0, rel=1e-5)
    assert learned_volume(two, coin, np.arange(GEOM_VIEWS), "pear", cues) != pytest.approx(apple)  # the prior counts
    assert learned_volume(two, coin, np.arange(GEOM_VIEWS), "apple", cues * 2) != pytest.approx(apple)  # so do the cues
    # the answer takes the two-photo volume, and keeps every part
    card = {"method": "pairwise_geom", "encoder": "efficientnet-lite0"}
    side = TwoViewAnswer(90.0, method="pairwise_two_view_coin", parts={"pairwise_two_view": 81.0, "coin_two_view": 100.0})
    answer = estimate_photo("lunch", inputs, card, "apple", FOODS, np.arange(GEOM_VIEWS), str(tmp_path / "lunch.json"),
                            str(tmp_path / "lunch.glb"), log=lambda *_: None, reference=coin, two_view=side, plausibility=False)
    assert answer["volume_ml"] == 90.0 and answer["method"] == "pairwise_two_view_coin"
    assert set(answer["parts"]) == {"pairwise_geom", "pairwise_two_view", "coin_two_view"}
    assert answer["v_hat"] == pytest.approx(90.0 / 4.0)  # the mesh is scaled to it (V_recon 4)
    # with the top photo's own volume at weight 0.5: their geometric mean, and every part kept
    both = estimate_photo("lunch", inputs, card, "apple", FOODS, np.arange(GEOM_VIEWS), str(tmp_path / "lunch.json"),
                          str(tmp_path / "lunch.glb"), log=lambda *_: None, reference=coin, two_view=side, plausibility=False,
                          top_weight=0.5)
    assert both["volume_ml"] == pytest.approx(math.sqrt(90.0 * answer["parts"]["pairwise_geom"]))
    assert both["parts"] == answer["parts"] and both["two_photo_top_weight"] == 0.5 and answer["two_photo_top_weight"] == 0.0

