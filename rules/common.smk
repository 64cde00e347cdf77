"""The plan (realscale.plan), wildcard constraints and the input functions of the rules."""

import os
import sys
from pathlib import Path

sys.path.insert(0, str(Path(workflow.basedir) / "workflow_scripts"))

from realscale import versions
from realscale.code_digest import CodeGraph
from realscale.layout import ID_REGEX
from realscale.methods import COIN_METHODS, TWO_VIEW_METHODS
from realscale.plan import make_plan, usable_items_sheet
from realscale.user_inputs import UNIT_REGEX

DATASET = config["dataset"]
SEED = DATASET["seed"]
DATASET_NOTES = []


def _note(message):
    DATASET_NOTES.append(message)
    print(f"realscale: {message}", file=sys.stderr)


PLAN = make_plan(config, log=_note)
FRAMES = PLAN.frames
SEGMENT, RECON, RECONS, ENCODER = PLAN.segment, PLAN.recon, PLAN.recons, PLAN.encoder
# Backend settings only: which frames are reconstructed (and by which method, a wildcard) never
# changes a mesh, so it stays out of the reconstruct rule's params.
RECON_BACKEND = {
    k: v for k, v in config["reconstruct"].items() if k not in ("method", "frames")
}
# onnx: embedding jobs run results/encoders/{encoder}.onnx without torch (rule export_encoder).
RUNTIME = config["features"]["runtime"]
# Without dataset.skip_invalid every item passes its checks or the run stops at item_sheets.
PLANNED_SHEET = PLAN.items.reset_index(drop=True)[["item_id", "split"]]


wildcard_constraints:
    item=ID_REGEX,
    frame=r"f\d\d",
    segment=r"provided|grabcut|sam",
    recon=r"silhouette|command|external|oracle",
    encoder=r"[a-z0-9\-]+",
    method=r"[a-z_]+",
    views=r"\d+",
    name=UNIT_REGEX,  # a photo in inputs/, or one of its foods: <photo>~<k>


CODE_GRAPH = CodeGraph(Path(workflow.basedir) / "workflow_scripts")


def code_version_of(script):
    """A digest of a rule's script (the path its ``script:`` gives) and of every library module
    the script imports, transitively: a param, so that editing any module a rule reaches reruns
    it (Snakemake's code trigger sees only the script itself). Each file is read once per parse.
    """
    return CODE_GRAPH.digest(Path(workflow.basedir) / "rules" / script)


def gated_sheet():
    """Items that pass their input checks (id, split).

    Without dataset.skip_invalid, the plan's items: the DAG is known at parse time. With it,
    the usable_items checkpoint's table (read once per change): while it is still to run,
    Snakemake defers the jobs that ask, and builds them once it has run.
    """
    if not DATASET["skip_invalid"]:
        return PLANNED_SHEET
    path = checkpoints.usable_items.get().output[0]
    return usable_items_sheet(path, os.stat(path).st_mtime_ns)


def gated_items(split=None):
    """Ids of the items the aggregate stages use (all, or one split)."""
    sheet = gated_sheet()
    return list(sheet.item_id if split is None else sheet.item_id[sheet.split == split])


def encoder_version(wildcards):
    return versions.feature_version(wildcards.encoder)


item_dir = PLAN.item_dir


def item_photos(wildcards):
    return PLAN.frame_files(wildcards.item, "photos")


def dataset_masks(wildcards):
    return PLAN.frame_files(wildcards.item, "masks")


def exported_encoder(wildcards):
    """The exported encoder an embedding job runs (features.runtime: onnx), else nothing."""
    if RUNTIME != "onnx":
        return {}
    return {"onnx": f"results/encoders/{wildcards.encoder}.onnx"}


def embed_inputs(wildcards):
    """An item's photos and, per reconstructor, the render folders of its reconstructed frames."""
    inputs = {"photos": item_photos(wildcards), **exported_encoder(wildcards)}
    for recon in RECONS:
        inputs[f"renders_{recon}"] = [  # sorted: the rows of the output
            f"results/renders/{recon}/{item}/{frame}"
            for item, frame in PLAN.recon_frame_pairs([wildcards.item])
        ]
    return inputs


def recon_inputs(wildcards):
    folder = item_dir(wildcards.item)
    inputs = {
        "photo": f"{folder}/photos/{wildcards.frame}.png",
        "mask": f"results/masks/{SEGMENT}/{wildcards.item}/{wildcards.frame}.png",
    }
    if wildcards.recon == "oracle":
        inputs["gt_mesh"] = f"{folder}/mesh.ply"
    return inputs


def study_table_inputs(wildcards):
    return PLAN.study_table_inputs(wildcards.encoder, wildcards.recon, gated_items())


def study_inputs(wildcards, item_sheet="results/items.csv"):
    """What the Real-Scale Module's train, predict and CV jobs read: the sheets and the study table."""
    return {
        "item_sheet": item_sheet,
        "frame_sheet": "results/frames.csv",
        "study": f"results/studies/{wildcards.encoder}/{wildcards.recon}.npz",
    }


# What estimates fit on (estimate.train_items; rule estimate_item_sheet).
ESTIMATE_ITEM_SHEET = PLAN.estimate_item_sheet


def estimate_study_inputs(wildcards):
    return study_inputs(wildcards, ESTIMATE_ITEM_SHEET)


def train_settings(wildcards):
    """The train section for one method: the shared settings, then its own under ``methods``."""
    shared = {k: v for k, v in config["train"].items() if k != "methods"}
    own = (config["train"].get("methods") or {}).get(wildcards.method) or {}
    return {**shared, **own}


def estimate_train_settings(wildcards):
    """:func:`train_settings`, then ``estimate.train`` (and ``two_photo.train`` for two views)."""
    own = config["estimate"]["train"]
    if wildcards.method in TWO_VIEW_METHODS:
        own = {**own, **config["estimate"]["two_photo"]["train"]}
    return {**train_settings(wildcards), **own}


def every_mask():
    """The food mask of every frame of every usable item."""
    return PLAN.masks(gated_items())


def baseline_inputs(wildcards, item_sheet="results/items.csv"):
    """What a baseline's job and its CV read: the sheets, the foods and the references; for the
    coin methods every frame's food mask (the training frames fit them), and for the plate prior
    the silhouette reconstructions it scales."""
    method, pattern = wildcards.method, "results/meshes/silhouette/{item}/{frame}.json"
    plate = method.startswith("plate_prior")
    pairs = PLAN.recon_frame_pairs(gated_items()) if plate else []
    return {
        "item_sheet": item_sheet,
        "frame_sheet": "results/frames.csv",
        "sidecars": [pattern.format(item=item, frame=frame) for item, frame in pairs],
        "foods": DATASET["synthfood"]["foods_table"],
        "references": DATASET["reference_objects"],
        **({"masks": every_mask()} if method in COIN_METHODS else {}),
    }


def test_photos(wildcards):
    pattern = "{item_dir}/photos/{frame}.png"
    return PLAN.primary_files(pattern, gated_items("test"))


def test_renders(wildcards):
    pattern = f"results/renders/{RECON}/{{item}}/{{frame}}"
    return PLAN.primary_files(pattern, gated_items("test"))


def view_count(wildcards):
    return int(wildcards.views)


def primary_meshes(wildcards):
    """The canonical mesh of every test item's headline (primary) frame."""
    pattern = f"results/meshes/{wildcards.recon}/{{item}}/{{frame}}.ply"
    return PLAN.primary_files(pattern, gated_items("test"))
