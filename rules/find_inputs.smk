"""Input functions of the finders (rules/find.smk): the training photos they fit on."""


def training_photos(wildcards, kinds=("photos",)):
    """The sheets, and each training item's frame files of ``kinds`` (photos, masks)."""
    items = gated_items("train")
    files = {
        kind: [f for item in items for f in PLAN.frame_files(item, kind)]
        for kind in kinds
    }
    return {
        "item_sheet": "results/items.csv",
        "frame_sheet": "results/frames.csv",
        **files,
    }


def training_photos_and_masks(wildcards):
    return training_photos(wildcards, ("photos", "masks"))
