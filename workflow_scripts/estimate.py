"""Rule estimate: volume (mL), kcal and the real-scale mesh of one user photo, plus its picture."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from dataclasses import replace
from functools import partial

from realscale.estimate.answer import EstimateInputs, check_model_card, estimate_photo, learned_volume
from realscale.estimate.energy import with_guessed_food_intervals
from realscale.estimate.figure import estimate_figure
from realscale.find.food import mask_quality, photo_foods
from realscale.find.given_or_found import food_category, plate_checked_coin, scale_object
from realscale.find.view import photo_view, view_ranges
from realscale.foods import load_foods
from realscale.interval import with_interval
from realscale.io import image_size, load_image, read_json, write_json
from realscale.methods import TWO_PHOTO_METHODS
from realscale.references import load_references
from realscale.render import inference_view_indices, render_settings
from realscale.two_view import paired_references, side_photo_record, side_photo_volume

log = logs.configure(snakemake.log[0], "estimate")
with logs.reported_errors(log):
    inputs, params = snakemake.input, snakemake.params
    expected = {"encoder": params.encoder, "recon": params.recon, "feature_version": params.feature_version}
    card = check_model_card(inputs.card, expected, params.render, params.model_method)
    food = read_json(inputs.food, "food finding")
    category = food_category(
        inputs.get("category_file"),
        inputs.get("category_probe"),
        inputs.photo_feature,
        params.default_category,
        box_guess=food.get("category_guess"),
        food=food.get("index", 1),
        look=(inputs.photo, inputs.mask),
    )
    files = EstimateInputs(
        model=inputs.model,
        photo_feature=inputs.photo_feature,
        render_feature=inputs.render_feature,
        mesh=inputs.mesh,
        sidecar=inputs.sidecar,
        meta=inputs.meta,
        mask=inputs.mask,
        plate_mask=inputs.plate_mask,
        reference_fit=inputs.get("reference_fit", ""),
        plate_fit=inputs.get("plate_fit", ""),
    )
    original_size, photo_size = read_json(inputs.meta)["original_size"], image_size(inputs.photo)
    view_idx = inference_view_indices(params.render, params.views)
    references = load_references(inputs.references)
    scale = scale_object(
        inputs.get("ref_file"),
        inputs.get("coins"),
        references,
        params.coin_object,
        original_size,
        photo_size,
        cards_json=inputs.get("cards"),
        card_object=params.card_object,
    )
    coin_warnings = []
    if params.coin_plate_check:  # no coin trusted alone: the best disc, where the plate's size agrees
        scale, coin_warnings = plate_checked_coin(
            scale, inputs.get("coins"), inputs.plate_mask, references.get(params.coin_object),
            log=lambda message: log.info("%s: %s", snakemake.wildcards.name, message), sizes=(original_size, photo_size),
        )
    # the view from the plate's ellipse: the blend's reference part takes that view's correction
    view = None
    if params.view_from_plate:
        view = photo_view(load_image(inputs.plate_mask, mode="L") > 127, view_ranges(params.view_ranges))
    if view is not None:
        log.info("%s: %s view (the plate's minor to major axis %.3f: %.0f degrees up)",
                 snakemake.wildcards.name, view.view, view.plate_aspect, view.elevation_deg)
    two_view, two_view_warnings = None, []
    has_side_photo = "side_mask" in inputs.keys()
    if has_side_photo:  # a side photo of the food: estimate.two_photo.method, where both show a coin
        side_scale = scale_object(
            inputs.get("side_ref_file"), inputs.get("side_coins"), references, params.coin_object,
            read_json(inputs.side_meta)["original_size"], image_size(inputs.side_photo),
        )
        # a photo without a coin of its own takes a disc of the finder's that agrees with the other photo
        top_ref, side_ref, cross_checked, disagreed = paired_references(
            scale, side_scale, inputs.get("coins"), inputs.get("side_coins"), inputs.mask, inputs.side_mask,
            references.get(params.coin_object),
        )
        two_view_fit = read_json(inputs.two_view_fit, "two-photo fit")
        learned = None
        if "two_view_model" in inputs.keys():  # pairwise_two_view_coin: a learned two-view model too
            check_model_card(inputs.two_view_card, expected, params.render, "pairwise_two_view")
            # its volume from the food's cues of both photos (two_view.item_cues)
            learned = partial(learned_volume, replace(files, model=inputs.two_view_model), top_ref, view_idx, category.name)
        two_view, two_view_warnings = side_photo_volume(
            two_view_fit, category.name, inputs.mask, top_ref, inputs.side_mask, side_ref,
            foods_in_photo=len(inputs.get("others", [])) + 1, learned=learned, cross_checked=cross_checked,
            disagreed=disagreed,
        )
    unchecked = scale.found.get("disc") if scale.source == "unchecked" else None
    quality = mask_quality(load_image(inputs.mask, mode="L") > 127)
    foods = load_foods(inputs.foods)
    for problem in quality.problems:
        log.info("%s: mask check: %s", snakemake.wildcards.name, problem)
    answer = estimate_photo(
        snakemake.wildcards.name,
        files,
        card,
        category.name,
        foods,
        view_idx,
        snakemake.output.answer,
        snakemake.output.mesh,
        log=log.info,
        reference=scale.reference,
        blend=params.method if params.method != params.model_method else None,
        two_view=two_view,
        extra={
            "food_found": {k: v for k, v in food.items() if k != "plate"},
            "plate": food.get("plate"),
            "reference_object": scale.to_dict(),
            "unchecked_disc": unchecked,
            "category_found": category.to_dict(),
            "view": None if view is None else view.to_dict(),
            "mask_quality": quality.to_dict(),
        },
        extra_warnings=[*quality.problems, *coin_warnings, *two_view_warnings],
        plausibility=params.plausibility,
        mask_problems=quality.problems,
        category_guessed=category.source == "found",
        view="" if view is None else view.view,
        top_weight=params.two_photo_top_weight,
        category_top=category.top,
    )
    two_photos = answer["method"] in TWO_PHOTO_METHODS  # not where the side photo was refused
    if unchecked and two_photos and "top" in cross_checked:  # the pair used the top photo's disc: no hint
        answer = {**answer, "unchecked_disc": None, "warnings": [w for w in answer["warnings"] if w not in coin_warnings]}
        log.info("%s: the pair's coins cross-checked the top photo's unchecked disc: its warning above is dropped",
                 snakemake.wildcards.name)
    if has_side_photo:
        answer["side_photo"] = side_photo_record(side_scale, two_photos, top_ref, side_ref, cross_checked)
    calibration = read_json(inputs.interval, "interval calibration") if "interval" in inputs.keys() else None
    if calibration is not None and two_photos:
        calibration["two_view"] = (
            read_json(inputs.two_view_interval, "two-photo interval calibration")["model"]
            if "two_view_interval" in inputs.keys() else two_view_fit["interval"]
        )
    # a guessed food's mass and kcal intervals span the foods it may be, not its guess's alone
    answer = with_guessed_food_intervals(with_interval(answer, calibration), foods)
    log.info("%s: %s interval %s mL (%s)", snakemake.wildcards.name, f"{answer['interval_level']:.0%}", answer["interval_ml"], answer["interval_basis"])
    others = [read_json(path, "another food's estimate") for path in inputs.get("others", [])]
    if others:  # the first food's answer lists every food of the photo
        answer = {**answer, **photo_foods(answer, others)}
        log.info("%s: %d foods, %s", snakemake.wildcards.name, len(others) + 1, [f["category"] for f in [answer, *others]])
    write_json(snakemake.output.answer, answer)
    estimate_figure(
        snakemake.output.answer, inputs.photo, inputs.mask, inputs.renders, render_settings(params.render),
        snakemake.output.figure, plate_png=inputs.plate_mask,
        side=(inputs.side_photo, inputs.side_mask) if has_side_photo else None,
    )
