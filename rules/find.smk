"""The finders of a bare photo (the food, coins, bank cards, the food's category), fitted on the run's training photos."""


rule finder_shoot_item:
    """One synthfood item photographed for the finders (find.shoot): larger frames, coins, cards and bare tables."""
    input:
        foods=DATASET["synthfood"]["foods_table"],
        references=DATASET["reference_objects"],
    output:
        mesh="results/find/shoot/{item}/mesh.ply",
        meta="results/find/shoot/{item}/meta.json",
        photos=expand(
            "results/find/shoot/{{item}}/photos/{frame}.png", frame=SHOOT_FRAMES
        ),
        masks=expand(
            "results/find/shoot/{{item}}/masks/{frame}.png", frame=SHOOT_FRAMES
        ),
        plate_masks=expand(
            "results/find/shoot/{{item}}/plate_masks/{frame}.png", frame=SHOOT_FRAMES
        ),
    log:
        "logs/find/shoot/{item}.log",
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/synthfood_item.py"),
        category=shoot_category,
        seed=SEED,
        frames=SHOOT_FRAMES,
        photo=shoot_photo_config(),
    script:
        "../workflow_scripts/synthfood_item.py"


rule train_coin_finder:
    """Coin detector: Hough-circle proposals scored by a logistic fit on crop embeddings."""
    input:
        unpack(finder_photos),
    output:
        model="results/models/find/coins.json",
    log:
        "logs/find/train_coin_finder.log",
    benchmark:
        "benchmarks/out/find/train_coin_finder.tsv"
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/train_coin_finder.py"),
        find=config["find"],
    script:
        "../workflow_scripts/train_coin_finder.py"


rule train_card_finder:
    """Bank-card detector: quadrilateral proposals, rectified, scored by a logistic fit on crop embeddings."""
    input:
        unpack(finder_photos),
        references=DATASET["reference_objects"],
    output:
        model="results/models/find/cards.json",
    log:
        "logs/find/train_card_finder.log",
    benchmark:
        "benchmarks/out/find/train_card_finder.tsv"
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/train_card_finder.py"),
        find=config["find"],
    script:
        "../workflow_scripts/train_card_finder.py"


rule train_category_probe:
    """Food category: a linear probe on the photo features of the training items, or on the look
    of their food masks (find.category_features)."""
    input:
        unpack(category_probe_inputs),
    output:
        model="results/models/find/{encoder}/{recon}/category.json",
    log:
        "logs/find/train_category_probe/{encoder}/{recon}.log",
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/train_category_probe.py"),
        find=config["find"],
    script:
        "../workflow_scripts/train_category_probe.py"


rule train_food_finder:
    """The food's box in a bare photo: a cell scorer on the encoder's feature maps and a box regression (estimate.segment: learned)."""
    input:
        unpack(training_photos_and_masks),
    output:
        model="results/models/find/food.json",
    log:
        "logs/find/train_food_finder.log",
    benchmark:
        "benchmarks/out/find/train_food_finder.tsv"
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/train_food_finder.py"),
        find=config["find"],
        seed=SEED,
    script:
        "../workflow_scripts/train_food_finder.py"


rule train_plate_finder:
    """The plate's score: a logistic fit on what the plate finder measures of each candidate, so that a plate is reported only where there is one."""
    input:
        unpack(finder_photos_and_masks),
    output:
        model="results/models/find/plates.json",
    log:
        "logs/find/train_plate_finder.log",
    benchmark:
        "benchmarks/out/find/train_plate_finder.tsv"
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/train_plate_finder.py"),
        find=config["find"],
    script:
        "../workflow_scripts/train_plate_finder.py"
