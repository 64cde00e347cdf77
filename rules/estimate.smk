"""Estimate a user's own photo placed in inputs/: volume, kcal and a real-scale mesh."""

from realscale import versions
from realscale.layout import ID_REGEX


rule estimate_item_sheet:
    """results/items.csv with every item a training item: what estimates fit on (estimate.train_items)."""
    input:
        item_sheet="results/items.csv",
    output:
        item_sheet="results/for_estimates/items.csv",
    log:
        "logs/estimate_item_sheet.log",
    localrule: True
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/estimate_item_sheet.py"),
    script:
        "../workflow_scripts/estimate_item_sheet.py"


rule estimate_prepare:
    """Decode the photo (any format), downscale a huge one with a note, save it as PNG."""
    input:
        photo=estimate_photo,
    output:
        photo="estimates/work/{name}/photo.png",
        meta="estimates/work/{name}/photo.json",
    log:
        "logs/estimate/{name}/prepare.log",
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/estimate_prepare.py"),
    script:
        "../workflow_scripts/estimate_prepare.py"


checkpoint estimate_foods:
    """The foods of the photo, largest first: the one given beside it (<name>.mask.png or
    <name>.box.txt), else those that the food finder finds (estimate.segment: learned; rule
    train_food_finder), each with its box's category guess, else the one that estimate.segment
    finds. The k-th food (k >= 2) is estimated as estimates/<name>~<k>.json."""
    input:
        unpack(estimate_food_inputs),
    output:
        foods="estimates/work/{name}/foods.json",
    log:
        "logs/estimate/{name}/foods.log",
    wildcard_constraints:
        name=ID_REGEX,  # a photo, not one of its foods
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/estimate_foods.py"),
        method=estimate_segmenter,
    script:
        "../workflow_scripts/estimate_foods.py"


rule estimate_segment:
    """One food's mask (the given mask, or GrabCut in its given or found box, or
    estimate.segment's), and the photo's plate."""
    input:
        unpack(estimate_mask_inputs),
    output:
        mask="estimates/work/{name}/mask.png",
        # the plate's fitted ellipse (all black where none is found): a scale cue, and the warning's test
        plate_mask="estimates/work/{name}/plate_mask.png",
        # the food's entry in the photo's foods.json: how it was found, or that it was given
        food="estimates/work/{name}/food.json",
    log:
        "logs/estimate/{name}/segment.log",
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/estimate_segment.py"),
        method=estimate_segmenter,
        sam_checkpoint=config["segment"]["sam_checkpoint"],
    script:
        "../workflow_scripts/estimate_segment.py"


rule estimate_find:
    """The coins and the bank cards in the photo (rules train_coin_finder's and train_card_finder's detectors), each with its score."""
    input:
        photo="estimates/work/{name}/photo.png",
        coin_model="results/models/find/coins.json",
        card_model="results/models/find/cards.json",
    output:
        coins="estimates/work/{name}/coins.json",
        cards="estimates/work/{name}/cards.json",
    log:
        "logs/estimate/{name}/find.log",
    wildcard_constraints:
        name=ID_REGEX,  # once per photo, for all its foods
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/estimate_find.py"),
    script:
        "../workflow_scripts/estimate_find.py"


use rule reconstruct as estimate_reconstruct with:
    input:
        photo="estimates/work/{name}/photo.png",
        mask="estimates/work/{name}/mask.png",
    output:
        mesh="estimates/work/{name}/{recon}/mesh.ply",
        sidecar="estimates/work/{name}/{recon}/mesh.json",
    log:
        "logs/estimate/{name}/{recon}/reconstruct.log",
    benchmark:
        "benchmarks/out/estimate_reconstruct/{name}/{recon}.tsv"


use rule render_views as estimate_render with:
    input:
        mesh="estimates/work/{name}/{recon}/mesh.ply",
    output:
        views=directory("estimates/work/{name}/{recon}/renders"),
    log:
        "logs/estimate/{name}/{recon}/render.log",
    benchmark:
        "benchmarks/out/estimate_render/{name}/{recon}.tsv"


rule estimate_embed:
    input:
        unpack(exported_encoder),
        photo="estimates/work/{name}/photo.png",
        views="estimates/work/{name}/{recon}/renders",
    output:
        photo="estimates/work/{name}/{recon}/{encoder}/photo.npy",
        renders="estimates/work/{name}/{recon}/{encoder}/renders.npy",
    log:
        "logs/estimate/{name}/{recon}/{encoder}/embed.log",
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/estimate_embed.py"),
        weights=config["features"]["weights"],
        batch_size=config["features"]["batch_size"],
        version=encoder_version,
        runtime=RUNTIME,
    script:
        "../workflow_scripts/estimate_embed.py"


rule estimate:
    """estimates/<name>.json, .glb (metres) and .png (the one-page picture) of a photo's first
    food, which lists the photo's foods; estimates/<name>~<k>.* of its k-th."""
    input:
        unpack(estimate_inputs),
    output:
        answer="estimates/{name}.json",
        mesh="estimates/{name}.glb",
        figure="estimates/{name}.png",
    log:
        "logs/estimate/{name}/estimate.log",
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/estimate.py"),
        render=config["render"],
        views=config["predict"]["views"],
        encoder=ENCODER,
        recon=RECON,
        feature_version=versions.feature_version(ENCODER),
        default_category=config["estimate"]["category"],
        method=ESTIMATE_METHOD,
        model_method=ESTIMATE_MODEL,
        coin_object=config["find"]["coin_object"],
        card_object=config["find"]["card_object"],
        coin_plate_check=config["estimate"]["coin_plate_check"],
        view_from_plate=config["estimate"]["view_from_plate"],
        two_photo_top_weight=config["estimate"]["two_photo"]["top_weight"],
        view_ranges={
            key: config["dataset"]["synthfood"]["photo"][key]
            for key in ("top_elevation_deg", "elevation_deg", "side_elevation_deg")
        },
        plausibility=config["estimate"]["plausibility"],
    script:
        "../workflow_scripts/estimate.py"


rule estimate_all:
    """One row per food of each photo in inputs/; photos already estimated are not redone."""
    input:
        answers=expand("estimates/{name}.json", name=ESTIMATE_PHOTOS),
    output:
        table="estimates/all.csv",
    log:
        "logs/estimate/all.log",
    localrule: True
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/estimate_all.py"),
    script:
        "../workflow_scripts/estimate_all.py"
