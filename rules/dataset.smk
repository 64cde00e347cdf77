"""The embedded synthfood dataset: procedural foods at true scale, photographed with Blender."""


rule synthfood_item:
    """Generate one item's mesh and photograph every frame of it in one Blender session."""
    input:
        foods=DATASET["synthfood"]["foods_table"],
        lib=lib(
            "foods",
            "seeding",
            "synthfood/__init__",
            "synthfood/shapes",
            "synthfood/photo",
            "synthfood/materials",
            "synthfood/generate",
            "blender",
        ),
    output:
        mesh="data/synthfood/{item}/mesh.ply",
        meta="data/synthfood/{item}/meta.json",
        photos=expand("data/synthfood/{{item}}/photos/{frame}.png", frame=FRAMES),
        masks=expand("data/synthfood/{{item}}/masks/{frame}.png", frame=FRAMES),
        plate_masks=expand(
            "data/synthfood/{{item}}/plate_masks/{frame}.png", frame=FRAMES
        ),
    log:
        "logs/synthfood_item/{item}.log",
    benchmark:
        "benchmarks/out/synthfood_item/{item}.tsv"
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        category=item_category,
        seed=SEED,
        frames=FRAMES,
        photo=DATASET["synthfood"]["photo"],
    script:
        "../workflow_scripts/synthfood_item.py"


rule check_item:
    """Read one item's photos, given masks and ground-truth mesh; record (never raise) what is wrong."""
    input:
        unpack(item_check_inputs),
        lib=lib("checks", "segment", "mesh"),
    output:
        check="results/checks/{item}.json",
    log:
        "logs/check_item/{item}.log",
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        frames=FRAMES,
    script:
        "../workflow_scripts/check_item.py"


checkpoint item_sheets:
    """results/items.csv and results/frames.csv, the contract every later stage reads.

    A checkpoint: items that failed check_item are refused (naming each bad file) or, with
    --keep-going or dataset.skip_invalid, left out; the aggregate stages read the sheet to
    know which items to wait for.
    """
    input:
        metas=expand("data/synthfood/{item}/meta.json", item=ITEMS.item_id),
        checks=expand("results/checks/{item}.json", item=ITEMS.item_id),
        foods=DATASET["synthfood"]["foods_table"],
        lib=lib("dataset", "foods", "checks"),
    output:
        item_sheet="results/items.csv",
        frame_sheet="results/frames.csv",
        excluded="results/excluded_items.csv",
    log:
        "logs/item_sheets.log",
    localrule: True
    conda:
        "../envs/realscale.yaml"
    params:
        splits=dict(zip(ITEMS.item_id, ITEMS.split)),
        categories=dict(zip(ITEMS.item_id, ITEMS.category)),
    script:
        "../workflow_scripts/item_sheets.py"
