"""The dataset step: every adapter's items in the canonical layout, checked, then the item sheets.

synthfood generates its items (procedural foods at true scale, photographed with Blender); the
other adapters stage theirs from their source files.
"""

from pathlib import Path


rule synthfood_item:
    """Generate one item's mesh and photograph every frame of it in one Blender session."""
    input:
        foods=DATASET["synthfood"]["foods_table"],
        references=DATASET["reference_objects"],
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
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/synthfood_item.py"),
        category=item_category,
        seed=SEED,
        frames=FRAMES,
        photo=DATASET["synthfood"]["photo"],
    script:
        "../workflow_scripts/synthfood_item.py"


rule item_sheets:
    """results/items.csv and results/frames.csv, the contract every later stage reads, after
    checking every item's photos, given masks and ground-truth mesh (one process for all items;
    results/checks/{item}.json records each, and a later run re-reads only the items whose files
    changed). Items with problems are refused (naming each bad file) or, with
    dataset.skip_invalid, left out. Item chains do not wait for it: a bad file also fails its
    own chain. It runs first wherever it is ready, so its message lists
    every bad file."""
    input:
        metas=item_metas(),
        checked=GATE_FILES,
        foods=DATASET["synthfood"]["foods_table"],
        references=DATASET["reference_objects"],
    output:
        item_sheet="results/items.csv",
        frame_sheet="results/frames.csv",
        excluded="results/excluded_items.csv",
    log:
        "logs/item_sheets.log",
    priority: 100
    localrule: True
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/item_sheets.py"),
        item_inputs=ITEM_INPUTS,
        check_dir="results/checks",
        source_items=list(PLAN.source_items.values()),
        skipped=PLAN.skipped_at_scan,
        notes=DATASET_NOTES,
        skip_invalid=DATASET["skip_invalid"],
    script:
        "../workflow_scripts/item_sheets.py"


checkpoint usable_items:
    """With dataset.skip_invalid only: the items that passed their checks (id, split), which the
    aggregate stages read to know which items to wait for. Without it every item passes or the run
    stops, so the plan's items are the sheet's and no checkpoint is needed."""
    input:
        "results/items.csv",
    output:
        "results/usable_items.csv",
    log:
        "logs/usable_items.log",
    localrule: True
    run:
        # here, not at the top: the item checks read meshes (trimesh), which the parse need not
        from realscale.checks import write_usable_items

        count = write_usable_items(input[0], output[0])
        Path(log[0]).write_text(f"{count} items passed their checks\n")


# --------------------------------------------------------------------------- other datasets (docs/datasets.md)


rule stage_mesh:
    """One item's ground-truth mesh in metres, closed (against its base plane for MetaFood3D), and its volume."""
    input:
        source=source_mesh_file,
    output:
        mesh="data/{dataset}/{item}/mesh.ply",
        sidecar="data/{dataset}/{item}/mesh.json",
    log:
        "logs/stage_mesh/{dataset}/{item}.log",
    wildcard_constraints:
        dataset="metafood3d|omniobject3d|meshes_csv",
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/stage_mesh.py"),
        item=source_item,
        cfg=dataset_config,
    script:
        "../workflow_scripts/stage_mesh.py"


rule stage_photos:
    """One item's source frames as PNG photos and masks in the canonical layout, and its meta.json."""
    input:
        unpack(staged_mesh),
        sources=source_frame_files,
    output:
        photos=expand("data/{{dataset}}/{{item}}/photos/{frame}.png", frame=FRAMES),
        masks=expand("data/{{dataset}}/{{item}}/masks/{frame}.png", frame=FRAMES),
        # the known plate's fitted ellipse where the dataset names its plates (ECUSTFD), else all black
        plate_masks=expand(
            "data/{{dataset}}/{{item}}/plate_masks/{frame}.png", frame=FRAMES
        ),
        meta="data/{dataset}/{item}/meta.json",
    log:
        "logs/stage_photos/{dataset}/{item}.log",
    wildcard_constraints:
        dataset="metafood3d|omniobject3d|photos_csv|ecustfd",
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/stage_photos.py"),
        item=source_item,
        frames=source_frames,
    script:
        "../workflow_scripts/stage_photos.py"


rule photograph_mesh:
    """meshes_csv: photograph one staged mesh on the synthfood table scene (plate, table, camera from config)."""
    input:
        mesh="data/meshes_csv/{item}/mesh.ply",
        sidecar="data/meshes_csv/{item}/mesh.json",
        references=DATASET["reference_objects"],
    output:
        photos=expand("data/meshes_csv/{{item}}/photos/{frame}.png", frame=FRAMES),
        masks=expand("data/meshes_csv/{{item}}/masks/{frame}.png", frame=FRAMES),
        plate_masks=expand(
            "data/meshes_csv/{{item}}/plate_masks/{frame}.png", frame=FRAMES
        ),
        meta="data/meshes_csv/{item}/meta.json",
    log:
        "logs/photograph_mesh/{item}.log",
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/photograph_mesh.py"),
        item=source_item,
        frames=FRAMES,
        seed=SEED,
        photo=DATASET["synthfood"]["photo"],
    script:
        "../workflow_scripts/photograph_mesh.py"
