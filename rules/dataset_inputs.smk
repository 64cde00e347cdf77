"""Input functions of the dataset step (rules/dataset.smk): each item's source files and the gate's files."""

from pathlib import Path

from realscale.adapters import has
from realscale.layout import gate_paths

ITEM_INPUTS = [PLAN.gate_inputs(item) for item in PLAN.items.item_id]
GATE_FILES = [path for row in ITEM_INPUTS for path in gate_paths(row)]


def item_category(wildcards):
    return PLAN.items.loc[wildcards.item, "category"]


def item_metas():
    """Every item's meta.json (the item sheets are built from them)."""
    return [f"{item_dir(item)}/meta.json" for item in PLAN.items.item_id]


def source_item(wildcards):
    return PLAN.source_item(wildcards.item)


def source_frames(wildcards):
    return PLAN.source_frames[wildcards.item]


def source_mesh_file(wildcards):
    """The dataset's own mesh file, so that replacing it restages the item."""
    return PLAN.source_items[wildcards.item]["source_mesh"]


def source_frame_files(wildcards):
    return PLAN.source_frame_files(wildcards.item)


def dataset_config(wildcards):
    return DATASET[wildcards.dataset]


def staged_mesh(wildcards):
    """The staged ground-truth mesh and its sidecar, when the item's dataset has one."""
    if not has(wildcards.dataset, "mesh"):
        return {}
    folder = f"data/{wildcards.dataset}/{wildcards.item}"
    return {"mesh": f"{folder}/mesh.ply", "sidecar": f"{folder}/mesh.json"}
