"""All workflow Python: the item plan, wildcard constraints and input functions."""

import json
import os
import sys
from pathlib import Path

import pandas as pd

sys.path.insert(0, str(Path(workflow.basedir) / "workflow_scripts"))

from realscale import dataset as ds
from realscale import versions
from realscale import adapters
from realscale.methods import (
    BASELINE_METHODS,
    BLEND_METHODS,
    COIN_METHODS,
    LEARNED_METHODS,
)
from realscale.checks import gate_paths, write_usable_items
from realscale.code_digest import CodeGraph
from realscale.layout import ID_REGEX
from realscale.estimate import UNIT_REGEX, food_unit, unit_parts

DATASET = config["dataset"]
SEED = DATASET["seed"]
FRAMES = ds.frame_ids(DATASET["frames_per_item"])

# Which datasets are read: one (dataset.adapter), or a training and a test dataset.
TRAIN_DATASET = DATASET["train_dataset"] or DATASET["adapter"]
TEST_DATASET = DATASET["test_dataset"] or DATASET["adapter"]
DATASETS = list(dict.fromkeys([TRAIN_DATASET, TEST_DATASET]))
DATASET_NOTES = []


def _note(message):
    DATASET_NOTES.append(message)
    print(f"realscale: {message}", file=sys.stderr)


def _scan_datasets():
    """Scan every adapter dataset (folder listings, a workbook or a CSV) into source tables."""
    settings = adapters.ScanSettings(
        frames_per_item=DATASET["frames_per_item"],
        seed=SEED,
        test_fraction=DATASET["test_fraction"],
        skip_invalid=DATASET["skip_invalid"],
    )
    scans = {}
    for name in DATASETS:
        scans[name] = adapters.scan(name, DATASET[name], settings, log=_note)
        if name != "synthfood":  # its count is the plan's: nothing was read
            _note(scans[name].notes[0])
    return scans


SCANS = _scan_datasets()
ITEMS = adapters.combine_datasets(
    {name: SCANS[name].items for name in DATASETS}, TRAIN_DATASET, TEST_DATASET
)
DATASET_OF = dict(zip(ITEMS.item_id, ITEMS.dataset))
# Plain values (NaN as None) so they can be rule params.
SOURCE_ITEMS = {
    row["item_id"]: adapters.params_safe(row) for row in ITEMS.to_dict("records")
}
# One pass over the rows, in their order: a groupby per item costs ~2 ms an item at parse time.
SOURCE_FRAMES = {}
for _scan in SCANS.values():
    for _frame in _scan.frames.to_dict("records"):
        SOURCE_FRAMES.setdefault(_frame["item_id"], []).append(
            adapters.params_safe(_frame)
        )
SKIPPED_AT_SCAN = [
    adapters.params_safe(row)
    for scan in SCANS.values()
    for row in scan.skipped.to_dict("records")
]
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
# onnx: embedding jobs run results/encoders/{encoder}.onnx without torch (rule export_encoder).
RUNTIME = config["features"]["runtime"]
# Every reconstructor whose renders are embedded: the main one, then the ablations'.
RECONS = list(dict.fromkeys([RECON, *config["evaluate"]["extra_recons"]]))
METHODS, _left_out = adapters.methods_for(DATASETS, config["evaluate"]["methods"])
# A dataset's own photos say so in their frames; synthfood and meshes_csv photos show a coin
# only once rendered, when dataset.synthfood.photo.coins asks for one.
_shows_reference = any(
    (frame.get("ref_object") or "")
    for frames in SOURCE_FRAMES.values()
    for frame in frames
) or (
    bool({"synthfood", "meshes_csv"} & set(DATASETS))
    and float(DATASET["synthfood"]["photo"]["coins"]["probability"]) > 0
)
# The baselines that can run here; a blend runs where its reference baseline can (its learned
# part runs on every dataset).
_runnable = set(adapters.methods_for(DATASETS, list(BASELINE_METHODS))[0])
if not _shows_reference:
    _left_out += [
        f"{m} left out: no photo of dataset {', '.join(DATASETS)} shows a reference object"
        for m in METHODS
        if m in COIN_METHODS
    ]
    METHODS = [m for m in METHODS if m not in COIN_METHODS]
    _runnable -= set(COIN_METHODS)
_blocked = [
    m for m in METHODS if m in BLEND_METHODS and BLEND_METHODS[m][1] not in _runnable
]
_left_out += [
    f"{m} left out: its part {BLEND_METHODS[m][1]} cannot run here" for m in _blocked
]
METHODS = [m for m in METHODS if m not in _blocked]
for _line in _left_out:
    _note(_line)
adapters.check_reconstructors(DATASETS, [RECON, *config["evaluate"]["extra_recons"]])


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


_GATED_SHEET = {}
# Without dataset.skip_invalid every item passes its checks or the run stops at item_sheets.
PLANNED_SHEET = ITEMS.reset_index(drop=True)[["item_id", "split"]]


def gated_sheet():
    """Items that pass their input checks (id, split).

    Without dataset.skip_invalid, the plan's items: the DAG is known at parse time. With it,
    the usable_items checkpoint's table (read once per change): while it is still to run,
    Snakemake defers the jobs that ask, and builds them once it has run.
    """
    if not DATASET["skip_invalid"]:
        return PLANNED_SHEET
    path = checkpoints.usable_items.get().output[0]
    stamp = os.stat(path).st_mtime_ns
    if _GATED_SHEET.get("stamp") != (path, stamp):
        sheet = pd.read_csv(path, dtype=str)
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


def item_dir(item):
    """Where an item's photos, masks and ground-truth mesh live: data/{dataset}/{item}."""
    return f"data/{DATASET_OF[item]}/{item}"


def _frame_files(item, kind):
    """One file per frame of an item in the layout: kind is photos or masks."""
    return [f"{item_dir(item)}/{kind}/{frame}.png" for frame in FRAMES]


def item_photos(wildcards):
    return _frame_files(wildcards.item, "photos")


def dataset_masks(wildcards):
    return _frame_files(wildcards.item, "masks")


def _gate_inputs(item):
    """The files of one item that the item gate checks (plain values: a rule param)."""
    return {
        "item_id": item,
        "frame_ids": FRAMES,
        "photos": _frame_files(item, "photos"),
        "masks": _frame_files(item, "masks"),
        "gt_mesh": (
            None
            if DATASET_OF[item] in adapters.MESHLESS
            else f"{item_dir(item)}/mesh.ply"
        ),
    }


ITEM_INPUTS = [_gate_inputs(item) for item in ITEMS.item_id]
GATE_FILES = [path for row in ITEM_INPUTS for path in gate_paths(row)]


def exported_encoder(wildcards):
    """The exported encoder an embedding job runs (features.runtime: onnx), else nothing."""
    return (
        {"onnx": f"results/encoders/{wildcards.encoder}.onnx"}
        if RUNTIME == "onnx"
        else {}
    )


def embed_inputs(wildcards):
    """An item's photos and, per reconstructor, the render folders of its reconstructed frames."""
    inputs = {"photos": item_photos(wildcards), **exported_encoder(wildcards)}
    for recon in RECONS:
        inputs[f"renders_{recon}"] = [
            f"results/renders/{recon}/{wildcards.item}/{frame}"
            for frame in RECON_FRAMES[wildcards.item]  # sorted: the rows of the output
        ]
    return inputs


def recon_inputs(wildcards):
    inputs = {
        "photo": f"{item_dir(wildcards.item)}/photos/{wildcards.frame}.png",
        "mask": f"results/masks/{SEGMENT}/{wildcards.item}/{wildcards.frame}.png",
    }
    if wildcards.recon == "oracle":
        inputs["gt_mesh"] = f"{item_dir(wildcards.item)}/mesh.ply"
    return inputs


def item_metas():
    """Every item's meta.json (the item sheets are built from them)."""
    return [f"{item_dir(item)}/meta.json" for item in ITEMS.item_id]


def source_item(wildcards):
    """The adapter's row for an item (source paths, units, the dataset's own measurements), less its
    split: the split decides training, not staging, so a new split (a cross-dataset run) never
    restages an item."""
    return {
        key: value
        for key, value in SOURCE_ITEMS[wildcards.item].items()
        if key not in ("split", "dataset_split")
    }


def source_frames(wildcards):
    return SOURCE_FRAMES[wildcards.item]


def source_mesh_file(wildcards):
    """The dataset's own mesh file, so that replacing it restages the item."""
    return SOURCE_ITEMS[wildcards.item]["source_mesh"]


def source_frame_files(wildcards):
    """The dataset's own photos and masks of an item, so that replacing one restages it."""
    frames = SOURCE_FRAMES[wildcards.item]
    return [
        f[key] for f in frames for key in ("source_photo", "source_mask") if f.get(key)
    ]


def dataset_config(wildcards):
    return DATASET[wildcards.dataset]


def staged_mesh(wildcards):
    """The staged ground-truth mesh and its sidecar, when the item's dataset has one."""
    if wildcards.dataset in adapters.MESHLESS:
        return {}
    folder = f"data/{wildcards.dataset}/{wildcards.item}"
    return {"mesh": f"{folder}/mesh.ply", "sidecar": f"{folder}/mesh.json"}


def study_table_inputs(wildcards):
    """What the study table gathers for every usable item: the largest input list in the DAG
    (every frame of every item), read once per (encoder, recon) instead of once a model.
    """
    items = gated_items()
    return {
        "item_sheet": "results/items.csv",
        "frame_sheet": "results/frames.csv",
        "photo_features": expand(
            "results/features/{encoder}/photos/{item}.npy",
            encoder=wildcards.encoder,
            item=items,
        ),
        "render_features": expand(
            "results/features/{encoder}/renders/{recon}/{item}.npy",
            encoder=wildcards.encoder,
            recon=wildcards.recon,
            item=items,
        ),
        "sidecars": [
            f"results/meshes/{wildcards.recon}/{item}/{frame}.json"
            for item, frame in recon_frame_pairs(items)
        ],
        "masks": every_mask(),
    }


def study_inputs(wildcards):
    """What the Real-Scale Module's train, predict and CV jobs read: the sheets and the study table."""
    return {
        "item_sheet": "results/items.csv",
        "frame_sheet": "results/frames.csv",
        "study": f"results/studies/{wildcards.encoder}/{wildcards.recon}.npz",
    }


def train_settings(wildcards):
    """The train section for one method: the shared settings, then its own under ``methods``."""
    shared = {k: v for k, v in config["train"].items() if k != "methods"}
    own = (config["train"].get("methods") or {}).get(wildcards.method) or {}
    return {**shared, **own}


def estimate_train_settings(wildcards):
    """The settings of the model estimates use: :func:`train_settings`, then ``estimate.train``."""
    return {**train_settings(wildcards), **config["estimate"]["train"]}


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
    learned += [
        f"results/predictions/{ENCODER}/{RECON}/{m}.csv"
        for m in METHODS
        if m in BLEND_METHODS
    ]
    baselines = [
        f"results/predictions/baselines/{m}.csv"
        for m in METHODS
        if m in BASELINE_METHODS
    ]
    return baselines + learned


def cv_summary_files():
    """The CV summary of every method of metrics.csv's main rows (the main encoder and recon)."""
    return [
        (
            f"results/cv/baselines/{m}.json"
            if m in BASELINE_METHODS
            else f"results/cv/{ENCODER}/{RECON}/{m}.json"
        )
        for m in METHODS
    ]


def view_ablation_files():
    views = sorted(
        set(config["evaluate"]["ablation_views"]) | {config["predict"]["views"]}
    )
    views = [v for v in views if v <= config["render"]["views"]]
    return [
        f"results/predictions/{ENCODER}/{RECON}/views/pairwise_m{v}.csv" for v in views
    ]


def every_mask():
    """The food mask of every frame of every usable item."""
    return expand(
        "results/masks/{segment}/{item}/{frame}.png",
        segment=SEGMENT,
        item=gated_items(),
        frame=FRAMES,
    )


def baseline_masks(wildcards):
    """The food masks the coin methods measure (every frame: the training frames fit them)."""
    if wildcards.method not in COIN_METHODS:
        return {}
    return {"masks": every_mask()}


def baseline_sidecars(wildcards):
    """The silhouette reconstructions the plate prior scales (the other baselines need none)."""
    if not wildcards.method.startswith("plate_prior"):
        return []
    return [
        f"results/meshes/silhouette/{item}/{frame}.json"
        for item, frame in recon_frame_pairs(gated_items())
    ]


def test_photos(wildcards):
    return [
        f"{item_dir(item)}/photos/{PRIMARY_FRAME[item]}.png"
        for item in gated_items("test")
    ]


def test_renders(wildcards):
    return [
        f"results/renders/{RECON}/{item}/{PRIMARY_FRAME[item]}"
        for item in gated_items("test")
    ]


def view_count(wildcards):
    return int(wildcards.views)


def primary_meshes(wildcards):
    """The canonical mesh of every test item's headline (primary) frame."""
    return [
        f"results/meshes/{wildcards.recon}/{item}/{PRIMARY_FRAME[item]}.ply"
        for item in gated_items("test")
    ]


# --------------------------------------------------------------------------- estimates of your own photos

from realscale.estimate import SIDE_SUFFIX, discover_photos, discover_side_photos

ESTIMATE_PHOTOS = discover_photos("inputs")
# <name>.side.<ext>: a side photo of <name>'s food, for the two-photo estimate
ESTIMATE_SIDES = discover_side_photos("inputs")


def estimate_photo(wildcards):
    """The photo in inputs/ of an estimate unit (a photo, or its k-th food: <photo>~<k>)."""
    photo, _ = unit_parts(wildcards.name)
    sides = {f"{name}{SIDE_SUFFIX}": path for name, path in ESTIMATE_SIDES.items()}
    if photo not in ESTIMATE_PHOTOS and photo not in sides:
        raise ValueError(
            f"no photo named {photo!r} in inputs/ (found: {sorted(ESTIMATE_PHOTOS)})"
        )
    return ESTIMATE_PHOTOS.get(photo) or sides[photo]


def _given_mask(photo):
    path = Path("inputs") / f"{photo}.mask.png"
    return str(path) if path.is_file() else None


def estimate_food_inputs(wildcards):
    """The checkpoint estimate_foods's inputs: the prepared photo, a box beside it, the food finder."""
    photo = wildcards.name
    inputs = {
        "photo": f"estimates/work/{photo}/photo.png",
        "meta": f"estimates/work/{photo}/photo.json",
    }
    box = Path("inputs") / f"{photo}.box.txt"
    if box.is_file():
        inputs["box"] = str(box)
    if not _given_mask(photo) and config["estimate"]["segment"] == "learned":
        inputs["food_model"] = "results/models/find/food.json"
    return inputs


def estimate_mask_inputs(wildcards):
    photo, _ = unit_parts(wildcards.name)
    inputs = {
        "photo": f"estimates/work/{wildcards.name}/photo.png",
        "foods": f"estimates/work/{photo}/foods.json",
    }
    given = _given_mask(photo)
    if given:
        inputs["given"] = given
    return inputs


def estimate_segmenter(wildcards):
    """The given mask; else a given box prompts GrabCut; else estimate.segment."""
    photo, _ = unit_parts(wildcards.name)
    if _given_mask(photo):
        return "provided"
    method = config["estimate"]["segment"]
    if method == "learned" and (Path("inputs") / f"{photo}.box.txt").is_file():
        return "grabcut"
    return method


def photo_food_count(photo):
    """How many foods ``photo`` shows: one per line of a given box file, one for a given mask or a
    segmenter; else as many as the food finder finds (the checkpoint estimate_foods runs first).
    """
    box = Path("inputs") / f"{photo}.box.txt"
    if _given_mask(photo):
        return 1
    if box.is_file():
        return max(1, sum(1 for line in box.read_text().splitlines() if line.strip()))
    if config["estimate"]["segment"] != "learned":
        return 1
    foods = checkpoints.estimate_foods.get(name=photo).output.foods
    with open(foods) as handle:
        return len(json.load(handle)["foods"])


ESTIMATE_METHOD = config["estimate"]["method"]
# A blend estimates with its learned part's model, and its reference part's fit on this workflow's
# training photos.
ESTIMATE_MODEL = BLEND_METHODS.get(ESTIMATE_METHOD, (ESTIMATE_METHOD,))[0]


def estimate_model_files():
    """The model used for estimates (estimate.method): estimate.model_dir, else the one this workflow
    trains for them (estimate.own_model, with estimate.train's settings), else the main job's.
    """
    own = "for_estimates/" if config["estimate"]["own_model"] else ""
    folder = (
        config["estimate"]["model_dir"]
        or f"results/models/{ENCODER}/{RECON}/{own}{ESTIMATE_MODEL}"
    )
    return {"model": f"{folder}/model.pt", "card": f"{folder}/model.json"}


def two_view_inputs(photo):
    """The side photo's mask and coin, and coin_two_view's fit (and interval), of a two-photo estimate."""
    side = f"{photo}{SIDE_SUFFIX}"
    inputs = {
        "side_photo": f"estimates/work/{side}/photo.png",
        "side_meta": f"estimates/work/{side}/photo.json",
        "side_mask": f"estimates/work/{side}/mask.png",
        "two_view_fit": "results/models/reference/coin_two_view.json",
    }
    ref_file = Path("inputs") / f"{side}.ref.txt"
    if ref_file.is_file():
        inputs["side_ref_file"] = str(ref_file)
    else:
        inputs["side_coins"] = f"estimates/work/{side}/coins.json"
    return inputs


def estimate_interval_file():
    """The interval's calibration of the estimates' model (rule calibrate_interval); for a model
    of estimate.model_dir, its folder's interval.json where it has one."""
    if config["estimate"]["model_dir"]:
        path = Path(config["estimate"]["model_dir"]) / "interval.json"
        return {"interval": str(path)} if path.is_file() else {}
    scope = "for_estimates" if config["estimate"]["own_model"] else "main"
    return {
        "interval": f"results/intervals/{ENCODER}/{RECON}/{scope}/{ESTIMATE_METHOD}.json"
    }


def estimate_inputs(wildcards):
    photo, index = unit_parts(wildcards.name)
    work = f"estimates/work/{wildcards.name}/{RECON}"
    inputs = {
        "photo": f"estimates/work/{wildcards.name}/photo.png",
        "meta": f"estimates/work/{wildcards.name}/photo.json",
        "mask": f"estimates/work/{wildcards.name}/mask.png",
        "plate_mask": f"estimates/work/{wildcards.name}/plate_mask.png",
        "food": f"estimates/work/{wildcards.name}/food.json",
        "references": DATASET["reference_objects"],
        "mesh": f"{work}/mesh.ply",
        "sidecar": f"{work}/mesh.json",
        "renders": f"{work}/renders",
        "photo_feature": f"{work}/{ENCODER}/photo.npy",
        "render_feature": f"{work}/{ENCODER}/renders.npy",
        "foods": DATASET["synthfood"]["foods_table"],
        **estimate_model_files(),
        **estimate_interval_file(),
    }
    # <photo>.txt names its foods, one line each; a food without a line is guessed by the probe
    category_file = Path("inputs") / f"{photo}.txt"
    named = 0
    if category_file.is_file():
        inputs["category_file"] = str(category_file)
        named = sum(
            1 for line in category_file.read_text().splitlines() if line.strip()
        )
    if named < index:  # the category probe guesses it
        inputs["category_probe"] = (
            f"results/models/find/{ENCODER}/{RECON}/category.json"
        )
    ref_file = Path("inputs") / f"{photo}.ref.txt"
    if ref_file.is_file():
        inputs["ref_file"] = str(ref_file)
    else:  # the coin detector looks for a coin, once per photo
        inputs["coins"] = f"estimates/work/{photo}/coins.json"
    if index == 1:
        if photo in ESTIMATE_SIDES:  # a side photo of the food: coin_two_view
            inputs.update(two_view_inputs(photo))
        # the first food's answer lists the photo's other foods
        inputs["others"] = [
            f"estimates/{food_unit(photo, k)}.json"
            for k in range(2, photo_food_count(photo) + 1)
        ]
    # a blend's reference part, used where a coin is given or found
    if ESTIMATE_METHOD in BLEND_METHODS:
        inputs["reference_fit"] = (
            f"results/models/reference/{BLEND_METHODS[ESTIMATE_METHOD][1]}.json"
        )
    return inputs
