"""Input functions of the finders (rules/find.smk): the training photos they fit on."""

from realscale.adapters.synthfood import planned_categories
from realscale.find.shoot import merged, shoot_items


def training_photos(wildcards, kinds=("photos",)):
    """The sheets, and the frame files of ``kinds`` (photos, masks) of each item the estimates
    fit on (estimate.train_items)."""
    items = gated_items(None if PLAN.estimates_fit_every_item else "train")
    files = {
        kind: [f for item in items for f in PLAN.frame_files(item, kind)]
        for kind in kinds
    }
    return {
        "item_sheet": ESTIMATE_ITEM_SHEET,
        "frame_sheet": "results/frames.csv",
        **files,
    }


def training_photos_and_masks(wildcards):
    return training_photos(wildcards, ("photos", "masks"))


def category_probe_inputs(wildcards):
    """The training photos and masks (find.category_features: look), or the study table's features."""
    if config["find"]["category_features"] == "look":
        return training_photos_and_masks(wildcards)
    study = f"results/studies/{wildcards.encoder}/{wildcards.recon}.npz"
    return {"item_sheet": ESTIMATE_ITEM_SHEET, "study": study}


# The finders' own photos (realscale.find.shoot): built only where an estimate needs a finder.
SHOOT = config["find"]["shoot"]
SHOOT_ITEMS = shoot_items(
    planned_categories(DATASET["synthfood"]) if SHOOT["items"] else [],
    int(SHOOT["items"]),
)
SHOOT_FRAMES = [f"f{i:02d}" for i in range(int(SHOOT["frames_per_item"]))]


def shoot_category(wildcards):
    return SHOOT_ITEMS[wildcards.item]


def shoot_photo_config():
    """The run's synthfood scene with find.shoot.photo on top."""
    return merged(DATASET["synthfood"]["photo"], SHOOT["photo"])


def finder_photos(wildcards, kinds=("photos",)):
    """The training photos of ``kinds`` and the meta.json of each shoot item."""
    return {
        **training_photos(wildcards, kinds),
        "shoot": [f"results/find/shoot/{item}/meta.json" for item in SHOOT_ITEMS],
    }


def finder_photos_and_masks(wildcards):
    return finder_photos(wildcards, ("photos", "masks"))
