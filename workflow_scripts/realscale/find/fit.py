"""Fitting the finders on a run's training photos, from its item and frame sheets."""

from __future__ import annotations

from typing import Callable, Mapping

import numpy as np
import pandas as pd

from ..io import cell_text, load_image
from ..segment.boxes import parse_box
from ..study import read_study_table
from . import cards
from .category import fit_category_probe, look_features
from .coins import Embed, fit_detector, photo_proposals
from .food import mask_box
from .food_box import box_feature, fit_food_box_finder
from .plates import fit_plate_scorer, plate_photo
from .shoot import with_shoot
from .segmenter import fit_food_segmenter

Log = Callable[[str], None]


# A finder that cannot be fitted writes ``{"model": None, "reason": ...}``, which estimates read as "none".


def training_frames(items_csv: str, frames_csv: str, split: str = "train") -> pd.DataFrame:
    """The frame sheet's rows of ``split`` items, with each item's category."""
    items = pd.read_csv(items_csv, dtype={"item_id": str, "split": str, "category": str})
    frames = pd.read_csv(frames_csv, dtype={"item_id": str, "frame_id": str, "ref_box": str, "ref_object": str})
    keep = items[items.split == split][["item_id", "category"]]
    return frames.merge(keep, on="item_id", how="inner")


def finder_frames(items_csv: str, frames_csv: str, shoot_metas, log: Log = print) -> pd.DataFrame:
    """The training photos of the coin, card and plate finders: the run's training frames and the
    finders' own photos (``find.shoot``), in one sheet."""
    run = training_frames(items_csv, frames_csv)
    frames = with_shoot(run, shoot_metas)
    log(f"{len(run)} training photos and {len(frames) - len(run)} of the finders' own (find.shoot)")
    return frames


def fit_coins_on_frames(
    frames: pd.DataFrame, embed: Embed | None, l2: float, min_found_share: float = 0.0, log: Log = print,
    features: str = "embedding",
) -> dict:
    """The coin detector fitted on ``frames``' photos, as its JSON; a frame's coin is its
    ``ref_box`` where its ``ref_object`` is a coin (cards and plates are not discs to find here).
    ``features`` (``coins.FEATURE_KINDS``) describe the proposals; ``embed`` serves an embedding.

    Training photos without a coin on which a proposal lands leave nothing to learn from, and a
    detector that finds the coin in fewer than ``min_found_share`` of its own training photos is
    not to be trusted with a scale: the file then says why, and estimates find no coin."""
    photos = []
    for n, row in enumerate(frames.itertuples(index=False), start=1):
        name = cell_text(getattr(row, "ref_object", ""))
        box = parse_box(cell_text(getattr(row, "ref_box", ""))) if name.startswith("coin") else None
        photos.append(photo_proposals(load_image(row.photo), embed, box, features))
        if n % 50 == 0 or n == len(frames):
            log(f"proposals of {n}/{len(frames)} training photos")
    if not any(p.matches.any() for p in photos):
        reason = f"none of the {len(photos)} training photos has a coin that the proposals reach"
        log(f"coin detector not fitted: {reason}; estimates will find no coin")
        return {"model": None, "reason": reason}
    detector = fit_detector(photos, l2=l2, features=features)
    log(f"coin detector: threshold {detector.threshold:.3f}; on its training photos {detector.info}")
    found = detector.info["train_found_share"]
    if found < min_found_share:
        reason = (
            f"the detector finds the coin in {found:.0%} of its own training photos (find.coin_min_found_share "
            f"{min_found_share:.0%}): too unreliable to set a scale; train it where the coins are larger in the "
            "photos (a real dataset such as ECUSTFD)"
        )
        log(f"coin detector not used: {reason}")
        return {"model": None, "reason": reason, "fitted": detector.to_dict()}
    return detector.to_dict()


def fit_plates_on_frames(frames: pd.DataFrame, l2: float, log: Log = print) -> dict:
    """The plate scorer fitted on ``frames``' photos, their plate masks and food masks, as its
    JSON; a dataset without plate masks (a ``plate_mask`` column) leaves nothing to learn from,
    and the file then says why (estimates then take the unscored plate finder's plate)."""
    if "plate_mask" not in frames or not frames.plate_mask.map(cell_text).any():
        reason = "the training photos have no plate masks"
        log(f"plate scorer not fitted: {reason}")
        return {"model": None, "reason": reason}
    photos = []
    for n, row in enumerate(frames.itertuples(index=False), start=1):
        plate_path = cell_text(row.plate_mask)
        plate = load_image(plate_path, mode="L") > 127 if plate_path else None
        photos.append(plate_photo(row.photo, plate, load_image(row.mask, mode="L") > 127))
        if n % 50 == 0 or n == len(frames):
            log(f"plate candidates of {n}/{len(frames)} training photos")
    try:
        scorer = fit_plate_scorer(photos, l2=l2)
    except ValueError as exc:
        log(f"plate scorer not fitted: {exc}")
        return {"model": None, "reason": str(exc)}
    log(f"plate scorer: threshold {scorer.threshold:.3f}; on its training photos {scorer.info}")
    return scorer.to_dict()


def fit_cards_on_frames(frames: pd.DataFrame, embed: Embed, references: Mapping, l2: float, log: Log = print) -> dict:
    """The card detector fitted on ``frames``' photos, as its JSON; a frame's card is its
    ``ref_box`` where its ``ref_object`` is a rectangle of ``references`` (a bank card).

    Where no training photo shows a card that the proposals reach, the file says so and
    estimates look for no card."""
    names = [cell_text(getattr(row, "ref_object", "")) for row in frames.itertuples(index=False)]
    shown = [name in references and references[name].shape == "rectangle" for name in names]
    photos = []
    if any(shown):  # without a card to learn from, the photos are not even proposed on
        for n, (row, is_card) in enumerate(zip(frames.itertuples(index=False), shown), start=1):
            box = parse_box(cell_text(getattr(row, "ref_box", ""))) if is_card else None
            photos.append(cards.photo_proposals(load_image(row.photo), embed, box).labelled)
            if n % 50 == 0 or n == len(frames):
                log(f"card proposals of {n}/{len(frames)} training photos")
    if not any(p.matches.any() for p in photos):
        reason = (
            f"none of the {len(frames)} training photos has a card that the proposals reach ({sum(shown)} show one; "
            "dataset.synthfood.photo.cards.probability puts cards in synthfood's photos)"
        )
        log(f"card detector not fitted: {reason}; estimates will find no card")
        return {"model": None, "reason": reason}
    detector = cards.fit_card_detector(photos, l2=l2)
    log(f"card detector: threshold {detector.threshold:.3f}; on its training photos {detector.info}")
    return detector.to_dict()


def fit_category_on_study(study_npz: str, items_csv: str, l2: float, log: Log = print) -> dict:
    """The category probe fitted on the study table's photo features of the training items, as
    its JSON (saying why not, where the training items show fewer than two categories)."""
    table = read_study_table(study_npz)
    items = pd.read_csv(items_csv, dtype={"item_id": str, "split": str, "category": str}).set_index("item_id")
    photo_items = table.photo_item.astype(str)
    train = np.array([items.split.get(item) == "train" for item in photo_items])
    categories = items.category.reindex(photo_items[train]).to_numpy()
    return _category_probe_json(table.photo_feats[train], categories, photo_items[train], l2, "encoder", log)


def _category_probe_json(features, categories, items, l2: float, kind: str, log: Log, what: str = "category probe") -> dict:
    """The probe fitted on the training photos' ``kind`` features, as its JSON, or why not
    (fewer than two categories); ``what`` names it in the log."""
    if len(set(categories)) < 2:
        reason = f"the training photos show {len(set(categories))} category: nothing to tell apart"
        log(f"{what} not fitted: {reason}")
        return {"model": None, "reason": reason}
    probe = fit_category_probe(np.asarray(features), categories, items, l2=l2, kind=kind)
    log(f"{what} ({kind}): {len(probe.model.classes)} categories, 'unknown' below p = {probe.min_probability:.3f}; {probe.info}")
    return probe.to_dict()


def fit_category_on_looks(items_csv: str, frames_csv: str, l2: float, log: Log = print) -> dict:
    """The category probe fitted on the look of the training photos' food masks
    (:func:`.category.look_features`), as its JSON (saying why not, as :func:`fit_category_on_study`)."""
    frames = training_frames(items_csv, frames_csv)
    features, categories, items = [], [], []
    for n, row in enumerate(frames.itertuples(index=False), start=1):
        look = look_features(load_image(row.photo, mode="RGB"), load_image(row.mask, mode="L") > 127)
        if look is not None:
            features.append(look)
            categories.append(row.category)
            items.append(row.item_id)
        if n % 100 == 0 or n == len(frames):
            log(f"the look of {n}/{len(frames)} training photos")
    return _category_probe_json(features, categories, items, l2, "look", log)


#: The food finder's training photos at most (a seeded sample): their feature maps are held in
#: memory, about 3.4 MB each.
FOOD_MAX_PHOTOS = 600


def _food_box(row, mask: np.ndarray):
    """The frame's food box (its ``food_box``, else its mask's box); None for an empty mask."""
    box = parse_box(cell_text(getattr(row, "food_box", "")))
    return box if box is not None else mask_box(mask)


def fit_food_on_frames(
    frames: pd.DataFrame, maps, l2: float, seed: int, category_l2: float = 0.01, log: Log = print
) -> dict:
    """The food finder (segmenter, box and the category of a box) fitted on ``frames``' photos,
    their dataset masks, food boxes and items' categories."""
    if len(frames) > FOOD_MAX_PHOTOS:
        frames = frames.sample(n=FOOD_MAX_PHOTOS, random_state=seed)
    features, masks, boxes, shapes = [], [], [], []
    for n, row in enumerate(frames.itertuples(index=False), start=1):
        photo = load_image(row.photo)
        features.append(maps(photo))
        masks.append(load_image(row.mask, mode="L") > 127)
        boxes.append(_food_box(row, masks[-1]))
        shapes.append(photo.shape[:2])
        if n % 50 == 0 or n == len(frames):
            log(f"feature maps of {n}/{len(frames)} training photos")
    segmenter = fit_food_segmenter(features, masks, l2=l2, seed=seed)
    log(f"food segmenter: fitted on {segmenter.info}")
    with_box = [i for i, box in enumerate(boxes) if box is not None]
    finder = fit_food_box_finder(
        [features[i] for i in with_box], [boxes[i] for i in with_box], [shapes[i] for i in with_box], segmenter, seed=seed
    )
    log(f"food box finder: fitted on {finder.info}")
    return {**finder.to_dict(), "category": _fit_box_category(frames, features, boxes, shapes, with_box, category_l2, log)}


def _fit_box_category(frames, features, boxes, shapes, with_box, l2: float, log: Log) -> dict:
    """The category probe on the features of each training photo's food box, as its JSON (saying
    why not, where the photos show fewer than two categories)."""
    categories = frames.category.astype(str).to_numpy()[with_box]
    x = np.stack([box_feature(features[i], boxes[i], shapes[i]) for i in with_box]) if with_box else np.zeros((0, 0))
    items = frames.item_id.astype(str).to_numpy()[with_box]
    return _category_probe_json(x, categories, items, l2, "encoder", log, what="box category probe")
