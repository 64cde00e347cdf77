"""The finders of a bare photo (coins, the food's category), fitted on the run's training photos."""


def coin_finder_inputs(wildcards):
    """The sheets and every photo of the training items (their coins' boxes are in the frame sheet)."""
    return {
        "item_sheet": "results/items.csv",
        "frame_sheet": "results/frames.csv",
        "photos": [
            f"{item_dir(item)}/photos/{frame}.png"
            for item in gated_items("train")
            for frame in FRAMES
        ],
    }


rule train_coin_finder:
    """Coin detector: Hough-circle proposals scored by a logistic fit on crop embeddings."""
    input:
        unpack(coin_finder_inputs),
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


rule train_category_probe:
    """Food category: a linear probe on the photo features of the training items."""
    input:
        item_sheet="results/items.csv",
        study="results/studies/{encoder}/{recon}.npz",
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


def food_segmenter_inputs(wildcards):
    """The sheets, and every photo of the training items with its dataset mask."""
    items = gated_items("train")
    return {
        "item_sheet": "results/items.csv",
        "frame_sheet": "results/frames.csv",
        "photos": [f"{item_dir(i)}/photos/{f}.png" for i in items for f in FRAMES],
        "masks": [f"{item_dir(i)}/masks/{f}.png" for i in items for f in FRAMES],
    }


rule train_food_segmenter:
    """Prompt-free food masks: a logistic decoder on the encoder's feature maps (estimate.segment: learned)."""
    input:
        unpack(food_segmenter_inputs),
    output:
        model="results/models/find/food.json",
    log:
        "logs/find/train_food_segmenter.log",
    benchmark:
        "benchmarks/out/find/train_food_segmenter.tsv"
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/train_food_segmenter.py"),
        find=config["find"],
        seed=SEED,
    script:
        "../workflow_scripts/train_food_segmenter.py"
