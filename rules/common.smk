"""All workflow Python: the item plan, wildcard constraints and input functions."""

import os
import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(workflow.basedir) / "workflow_scripts"))

from realscale import dataset as ds
from realscale.foods import load_foods
from realscale import versions
from realscale.checks import EXCLUDE_ENV

LIB = Path(workflow.basedir) / "workflow_scripts" / "realscale"
DATASET = config["dataset"]
SEED = DATASET["seed"]
FOODS = load_foods(DATASET["synthfood"]["foods_table"])


def _synthfood_categories():
    wanted = DATASET["synthfood"]["categories"]
    if wanted == "all":
        return list(FOODS)
    unknown = [c for c in wanted if c not in FOODS]
    if unknown:
        raise ValueError(
            f"config dataset.synthfood.categories: unknown categories {unknown}; "
            f"{DATASET['synthfood']['foods_table']} has {sorted(FOODS)}"
        )
    return list(wanted)


PLAN = ds.plan_synthfood(
    _synthfood_categories(),
    DATASET["synthfood"]["items_per_category"],
    DATASET["frames_per_item"],
    SEED,
    DATASET["test_fraction"],
    DATASET["synthfood"]["item_counts"],
)
ITEMS = PLAN.items
FRAMES = PLAN.frames
RECON_FRAMES = {
    item: ds.recon_frames(item, FRAMES, config["reconstruct"]["frames"], SEED)
    for item in ITEMS.item_id
}
PRIMARY_FRAME = {
    item: ds.frame_order(item, frames, SEED)[0] for item, frames in RECON_FRAMES.items()
}

SEGMENT = config["segment"]["method"]
RECON = config["reconstruct"]["method"]
# Backend settings only: which frames are reconstructed (and by which method, a wildcard) never
# changes a mesh, so it stays out of the reconstruct rule's params.
RECON_BACKEND = {
    k: v for k, v in config["reconstruct"].items() if k not in ("method", "frames")
}
ENCODER = config["features"]["encoder"]
LEARNED_METHODS = [
    "image_direct",
    "image_only",
    "render_only",
    "pairwise",
    "pairwise_geom",
]
METHODS = config["evaluate"]["methods"]


wildcard_constraints:
    item=r"[A-Za-z0-9][A-Za-z0-9_.\-]*",
    frame=r"f\d\d",
    segment=r"provided|grabcut|sam",
    recon=r"silhouette|command|external|oracle",
    encoder=r"[a-z0-9\-]+",
    method=r"[a-z_]+",
    views=r"\d+",
    name=r"[A-Za-z0-9][A-Za-z0-9_.\-]*",


def lib(*modules):
    """Library files a rule depends on, so editing one reruns the rule (the code trigger misses imports)."""
    # Relative paths, so a moved or second checkout of the same code does not look like a
    # changed set of inputs (which would rerun every job).
    return [
        os.path.relpath(LIB / f"{m}.py") for m in ("__init__", "io", "errors", *modules)
    ]


_GATED_SHEET = {}


def gated_sheet():
    """Items that passed their input checks, from the item_sheets checkpoint (parsed once per change)."""
    path = checkpoints.item_sheets.get().output.item_sheet
    stamp = os.stat(path).st_mtime_ns
    if _GATED_SHEET.get("stamp") != (path, stamp):
        sheet = pd.read_csv(path, usecols=["item_id", "split"], dtype=str)
        _GATED_SHEET.update(stamp=(path, stamp), sheet=sheet)
    return _GATED_SHEET["sheet"]


def gated_items(split=None):
    """Ids of the items the aggregate stages use (all, or one split)."""
    sheet = gated_sheet()
    return list(sheet.item_id if split is None else sheet.item_id[sheet.split == split])


def recon_frame_pairs(items):
    """(item, frame) for every reconstructed frame of ``items``."""
    return [(item, frame) for item in items for frame in RECON_FRAMES[item]]


def encoder_version(wildcards):
    return versions.feature_version(wildcards.encoder)


def item_category(wildcards):
    return ITEMS.loc[wildcards.item, "category"]


def item_check_inputs(wildcards):
    return {
        "photos": item_photos(wildcards),
        "masks": dataset_masks(wildcards),
        "gt_mesh": f"data/synthfood/{wildcards.item}/mesh.ply",
    }


def item_photos(wildcards):
    return expand(
        "data/synthfood/{item}/photos/{frame}.png", item=wildcards.item, frame=FRAMES
    )


def dataset_masks(wildcards):
    return expand(
        "data/synthfood/{item}/masks/{frame}.png", item=wildcards.item, frame=FRAMES
    )


def recon_inputs(wildcards):
    inputs = {
        "photo": f"data/synthfood/{wildcards.item}/photos/{wildcards.frame}.png",
        "mask": f"results/masks/{SEGMENT}/{wildcards.item}/{wildcards.frame}.png",
    }
    if wildcards.recon == "oracle":
        inputs["gt_mesh"] = f"data/synthfood/{wildcards.item}/mesh.ply"
    return inputs


def training_inputs(wildcards):
    """Everything the Real-Scale Module reads, for all usable items (train and test rows are picked inside)."""
    items = gated_items()
    pairs = recon_frame_pairs(items)
    return {
        "item_sheet": "results/items.csv",
        "frame_sheet": "results/frames.csv",
        "photo_features": expand(
            "results/features/{encoder}/photos/{item}/{frame}.npy",
            encoder=wildcards.encoder,
            item=items,
            frame=FRAMES,
        ),
        "render_features": [
            f"results/features/{wildcards.encoder}/renders/{wildcards.recon}/{item}/{frame}.npy"
            for item, frame in pairs
        ],
        "sidecars": [
            f"results/meshes/{wildcards.recon}/{item}/{frame}.json"
            for item, frame in pairs
        ],
        "masks": expand(
            "results/masks/{segment}/{item}/{frame}.png",
            segment=SEGMENT,
            item=items,
            frame=FRAMES,
        ),
    }


def method_combos():
    """(encoder, recon, method) for every learned-method row of metrics.csv."""
    combos = [(ENCODER, RECON, m) for m in METHODS if m in LEARNED_METHODS]
    for recon in config["evaluate"]["extra_recons"]:
        if recon != RECON:
            combos += [
                (ENCODER, recon, m)
                for m in METHODS
                if m in LEARNED_METHODS and m != "image_direct"
            ]
    for encoder in config["evaluate"]["extra_encoders"]:
        if encoder != ENCODER:
            combos.append((encoder, RECON, "pairwise"))
    return combos


def prediction_files():
    learned = [f"results/predictions/{e}/{r}/{m}.csv" for e, r, m in method_combos()]
    baselines = [
        f"results/predictions/baselines/{m}.csv"
        for m in METHODS
        if m not in LEARNED_METHODS
    ]
    return baselines + learned


def view_ablation_files():
    views = sorted(
        set(config["evaluate"]["ablation_views"]) | {config["predict"]["views"]}
    )
    views = [v for v in views if v <= config["render"]["views"]]
    return [
        f"results/predictions/{ENCODER}/{RECON}/views/pairwise_m{v}.csv" for v in views
    ]


def real_scale_meshes(wildcards):
    return expand(
        "results/real_scale/{encoder}/{recon}/{item}.glb",
        encoder=ENCODER,
        recon=RECON,
        item=gated_items("test"),
    )


def baseline_sidecars(wildcards):
    return [
        f"results/meshes/silhouette/{item}/{frame}.json"
        for item, frame in recon_frame_pairs(gated_items())
    ]


def test_photos(wildcards):
    return [
        f"data/synthfood/{item}/photos/{PRIMARY_FRAME[item]}.png"
        for item in gated_items("test")
    ]


def test_renders(wildcards):
    return [
        f"results/renders/{RECON}/{item}/{PRIMARY_FRAME[item]}"
        for item in gated_items("test")
    ]


def view_count(wildcards):
    return int(wildcards.views)


def primary_mesh(wildcards):
    """The canonical mesh of a test item's headline (primary) frame."""
    return f"results/meshes/{wildcards.recon}/{wildcards.item}/{PRIMARY_FRAME[wildcards.item]}.ply"


# --------------------------------------------------------------------------- estimates of your own photos

from realscale.estimate import discover_photos

ESTIMATE_PHOTOS = discover_photos("inputs")


def estimate_photo(wildcards):
    if wildcards.name not in ESTIMATE_PHOTOS:
        raise ValueError(
            f"no photo named {wildcards.name!r} in inputs/ (found: {sorted(ESTIMATE_PHOTOS)})"
        )
    return ESTIMATE_PHOTOS[wildcards.name]


def _given_mask(name):
    path = Path("inputs") / f"{name}.mask.png"
    return str(path) if path.is_file() else None


def estimate_mask_inputs(wildcards):
    inputs = {"photo": f"estimates/work/{wildcards.name}/photo.png"}
    given = _given_mask(wildcards.name)
    if given:
        inputs["given"] = given
    return inputs


def estimate_segmenter(wildcards):
    return "provided" if _given_mask(wildcards.name) else config["estimate"]["segment"]


def estimate_model_files():
    """The pairwise model used for estimates: estimate.model_dir, or the one this workflow trains."""
    folder = (
        config["estimate"]["model_dir"] or f"results/models/{ENCODER}/{RECON}/pairwise"
    )
    return {"model": f"{folder}/model.pt", "card": f"{folder}/model.json"}


def estimate_inputs(wildcards):
    work = f"estimates/work/{wildcards.name}/{RECON}"
    inputs = {
        "photo": f"estimates/work/{wildcards.name}/photo.png",
        "meta": f"estimates/work/{wildcards.name}/photo.json",
        "mask": f"estimates/work/{wildcards.name}/mask.png",
        "mesh": f"{work}/mesh.ply",
        "sidecar": f"{work}/mesh.json",
        "renders": f"{work}/renders",
        "photo_feature": f"{work}/{ENCODER}/photo.npy",
        "render_feature": f"{work}/{ENCODER}/renders.npy",
        "foods": DATASET["synthfood"]["foods_table"],
        **estimate_model_files(),
    }
    category_file = Path("inputs") / f"{wildcards.name}.txt"
    if category_file.is_file():
        inputs["category_file"] = str(category_file)
    return inputs


# --------------------------------------------------------------------------- run-time switches


onstart:
    # --keep-going is only known once execution starts. It reaches the check_item jobs
    # (local or on a cluster) through the environment, never a param: switching it must
    # not rerun the checks.
    if workflow.execution_settings.keep_going:
        os.environ[EXCLUDE_ENV] = "1"
