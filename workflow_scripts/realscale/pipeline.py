"""Glue between rule scripts and the library: each function is what one rule does.

The functions take paths and plain config values (never the Snakemake object),
so each rule's behaviour is testable without running Snakemake.
"""

from __future__ import annotations

from dataclasses import dataclass, fields
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np
import pandas as pd

from . import dataset as ds
from .errors import ConfigError, InputError
from .io import load_npy, read_json, write_json
from .seeding import rng_for, stable_seed

Log = Callable[[str], None]


# --------------------------------------------------------------------------- the study tables


def _key_from_path(path: str) -> tuple[str, str]:
    """(item, frame) from a path laid out as ``.../{item}/{frame}.<ext>``."""
    p = Path(path)
    return p.parent.name, p.stem


@dataclass
class Study:
    """Every photo of the dataset with its pairing, ready for the Real-Scale Module."""

    photos: pd.DataFrame  # one row per photo: item_id, frame_id, category, split, headline, pair_frame, V_recon, gt_volume_ml
    data: object  # scale_model.PairData
    priors: object = None  # scale_model.CategoryPriors of the train rows (prior-relative methods only)

    def index(self, split: str, headline_only: bool = False) -> np.ndarray:
        rows = self.photos.split == split
        if headline_only:
            rows &= self.photos.headline
        return np.flatnonzero(rows.to_numpy())


def load_sheets(items_csv: str, frames_csv: str, recon_frames_setting, seed: int):
    """The item and frame sheets, with each frame's split, headline flag and pairing frame."""
    items = pd.read_csv(items_csv, dtype={"item_id": str, "food_code": str})
    frames = pd.read_csv(frames_csv, dtype={"item_id": str, "frame_id": str})
    items = items.set_index("item_id", drop=False)
    missing = sorted(set(frames.item_id) - set(items.index))
    if missing:
        raise InputError(f"{frames_csv} names items missing from {items_csv}: {missing[:5]}", path=frames_csv)
    all_frames = frames.groupby("item_id").frame_id.apply(list).to_dict()
    recon = {item: ds.recon_frames(item, fr, recon_frames_setting, seed) for item, fr in all_frames.items()}
    primary = {item: ds.frame_order(item, fr, seed)[0] for item, fr in all_frames.items()}
    frames["split"] = items.loc[frames.item_id, "split"].to_numpy()
    frames["category"] = items.loc[frames.item_id, "category"].to_numpy()
    frames["headline"] = [primary[i] == f for i, f in zip(frames.item_id, frames.frame_id)]
    frames["pair_frame"] = [ds.pairing_frame(i, f, recon[i], seed) for i, f in zip(frames.item_id, frames.frame_id)]
    return items, frames


def _item_photo_features(
    frames: pd.DataFrame, paths: Mapping[str, str], item_frames: Mapping[str, list[str]]
) -> tuple[list[np.ndarray], int]:
    """f(x) of every frame row, from each item's ``(frames, d)`` file (rows in frame-id order), and d."""
    loaded: dict[str, np.ndarray] = {}
    for item in dict.fromkeys(frames.item_id):
        if item not in paths:
            raise InputError("no photo features for this item (is it in the workflow's inputs?)", item=item)
        loaded[item] = _load_features(paths[item], (len(item_frames[item]), None), (item, None))
    # The width most files agree on is the right one: one bad file must be the one named.
    dim = _majority([array.shape[1] for array in loaded.values()])
    for item, array in loaded.items():
        if array.shape[1] != dim:
            raise InputError(
                f"photo features in {paths[item]} are {array.shape}, expected "
                f"({len(item_frames[item])}, {dim}) like the other items",
                path=paths[item], item=item,
            )
    return [loaded[i][item_frames[i].index(f)] for i, f in zip(frames.item_id, frames.frame_id)], dim


def load_study(
    items_csv: str,
    frames_csv: str,
    photo_feature_paths: Sequence[str],
    render_feature_paths: Sequence[str],
    sidecar_paths: Sequence[str],
    mask_paths: Sequence[str],
    recon_frames_setting,
    seed: int,
    method: str,
    split: str | None = None,
) -> Study:
    """Load features once into memory and pair each photo with its item's reconstructed frame.

    ``split`` keeps only that split's photos (prediction needs no training rows).
    """
    from .baselines import geom_cues
    from .scale_model import PairData, uses_geom, uses_prior

    items, frames = load_sheets(items_csv, frames_csv, recon_frames_setting, seed)
    # Every frame of an item, in the order of the rows of its photo feature file.
    item_frames = {item: sorted(group.frame_id) for item, group in frames.groupby("item_id")}
    if split is not None:
        frames = frames[frames.split == split].reset_index(drop=True)
    photo_path = {Path(p).stem: p for p in photo_feature_paths}
    render_path = {Path(p).stem: p for p in render_feature_paths}
    sidecar = {_key_from_path(p): p for p in sidecar_paths}
    # An item's render file holds one (m, d) set per reconstructed frame, in frame order.
    recon = {
        item: ds.recon_frames(item, item_frames[item], recon_frames_setting, seed)
        for item in dict.fromkeys(frames.item_id)
    }
    render_keys = [(item, frame) for item in sorted(recon) for frame in recon[item]]
    render_row = {key: row for row, key in enumerate(render_keys)}

    def need(table: dict, key: tuple[str, str], what: str) -> str:
        if key not in table:
            raise InputError(f"no {what} for this frame (is it in the workflow's inputs?)", item=key[0], frame=key[1])
        return table[key]

    photo_feats, dim = _item_photo_features(frames, photo_path, item_frames)
    item_renders = {}
    for item in sorted(recon):
        if item not in render_path:
            raise InputError("no render features for this item (is it in the workflow's inputs?)", item=item)
        item_renders[item] = _load_features(render_path[item], (len(recon[item]), None, None), (item, None))
    n_views = _majority([array.shape[1] for array in item_renders.values()])
    for item, array in item_renders.items():
        if array.shape[1:] != (n_views, dim):
            raise InputError(
                f"render features in {render_path[item]} are {array.shape}, expected "
                f"({len(recon[item])}, {n_views}, {dim}) like the other items",
                path=render_path[item], item=item,
            )
    render_feats = [item_renders[item][recon[item].index(frame)] for item, frame in render_keys]
    v_recon = {key: float(read_json(need(sidecar, key, "reconstruction sidecar"))["V_recon"]) for key in render_keys}
    pairs = list(zip(frames.item_id, frames.pair_frame))
    for key in pairs:
        need(render_row, key, "render features")
    frames["V_recon"] = [v_recon[key] for key in pairs]
    frames["gt_volume_ml"] = items.loc[frames.item_id, "gt_volume_ml"].to_numpy(dtype=float)
    priors = None
    if method == "image_direct":
        target = frames.gt_volume_ml
    elif uses_prior(method):
        # Relative to the train rows' category priors; NaN where there are none (a test-only study,
        # whose predictions use the priors stored in the model).
        priors = training_priors(frames)
        prior_ml = priors.lookup(frames.category) if priors is not None else np.nan
        target = frames.gt_volume_ml / prior_ml
    else:
        target = frames.gt_volume_ml / frames.V_recon
    geom = None
    if uses_geom(method):
        masks = {_key_from_path(p): p for p in mask_paths}
        plate = frames.plate_mask.where(frames.plate_mask.notna(), None) if "plate_mask" in frames else [None] * len(frames)
        ref_box = frames.ref_box if "ref_box" in frames else [None] * len(frames)
        ref_size = frames.ref_size_m if "ref_size_m" in frames else [None] * len(frames)
        # Only a known plate's size is a cue: a rendered plate's true size is hidden from the model.
        known_plate = frames.plate_object.fillna("").astype(str).str.strip() != "" if "plate_object" in frames else None
        plate_size = (
            frames.plate_diameter_m.where(known_plate, None) if known_plate is not None else [None] * len(frames)
        )
        geom = np.stack(
            [
                geom_cues(need(masks, (i, f), "mask"), pm, rb, rs, ps)
                for i, f, pm, rb, rs, ps in zip(frames.item_id, frames.frame_id, plate, ref_box, ref_size, plate_size)
            ]
        )
    data = PairData(
        photo_feats=np.stack(photo_feats).astype(np.float32),
        render_feats=np.stack(render_feats).astype(np.float32),
        photo_render=np.array([render_row[key] for key in pairs], dtype=np.int64),
        target=target.to_numpy(dtype=np.float32),
        geom=None if geom is None else geom.astype(np.float32),
    )
    return Study(photos=frames.reset_index(drop=True), data=data, priors=priors)


def training_priors(photos: pd.DataFrame):
    """Category priors (mL) from the ``split == "train"`` rows, one gt volume per item; None without any.

    Returns a :class:`scale_model.CategoryPriors`: per category the geometric mean of its
    training items' gt volumes, and that of all training items as the fallback.
    """
    from .scale_model import CategoryPriors

    train = photos[photos.split == "train"].drop_duplicates("item_id")
    if train.empty:
        return None
    return CategoryPriors.from_items(train.category.astype(str), train.gt_volume_ml.to_numpy(dtype=float))


def split_validation(photos: pd.DataFrame, fraction: float, seed: int) -> tuple[np.ndarray, np.ndarray]:
    """Hold out about ``fraction`` of the items of ``photos``, stratified by category.

    Every photo of an item goes to the same side. round(fraction x items) items are held
    out in all, shared among the categories by largest remainder of fraction x their
    item count, and every category keeps at least one training item. Which items go is
    drawn per category from ``seed``, independent of row order. Returns (train, val)
    positional row indices into ``photos``, each ascending.
    """
    if not 0 <= fraction < 1:
        raise ConfigError(f"val_fraction: must be in [0, 1), got {fraction}")
    items = photos[["item_id", "category"]].astype(str).drop_duplicates()
    mixed = items.item_id[items.item_id.duplicated()]
    if len(mixed):
        raise InputError(f"item {mixed.iloc[0]!r} has photos in more than one category", item=mixed.iloc[0])
    by_category = {cat: sorted(group.item_id) for cat, group in items.groupby("category", sort=True)}
    quota = {cat: fraction * len(ids) for cat, ids in by_category.items()}
    n_val = {cat: min(int(np.floor(quota[cat])), len(ids) - 1) for cat, ids in by_category.items()}
    left = int(np.floor(fraction * len(items) + 0.5)) - sum(n_val.values())
    # Largest remainders first; seeded ties, so no category is favoured by its name.
    def remainder_first(cat: str) -> tuple[float, int]:
        return -(quota[cat] - np.floor(quota[cat])), stable_seed(seed, "val-tie", cat)

    for cat in sorted(by_category, key=remainder_first):
        if left <= 0:
            break
        if n_val[cat] < len(by_category[cat]) - 1:
            n_val[cat] += 1
            left -= 1
    val_items = set()
    for cat, ids in by_category.items():
        pick = rng_for(seed, "validation", cat).permutation(len(ids))[: n_val[cat]]
        val_items.update(ids[i] for i in pick)
    is_val = photos.item_id.astype(str).isin(val_items).to_numpy()
    return np.flatnonzero(~is_val), np.flatnonzero(is_val)


def _load_features(path: str, shape: tuple[int | None, ...], key: tuple[str, str]) -> np.ndarray:
    try:
        return load_npy(path, shape)
    except InputError as exc:
        raise exc.for_item(*key) from None


def _majority(values: list):
    """The most common value (the first seen on a tie)."""
    counts: dict = {}
    for value in values:
        counts[value] = counts.get(value, 0) + 1
    return max(counts, key=counts.get)


# --------------------------------------------------------------------------- train / predict


def train_config(train_config: Mapping, threads: int):
    from .training import TrainConfig

    known = {f.name for f in fields(TrainConfig)}
    values = {k: v for k, v in train_config.items() if k in known}
    values["hidden"] = tuple(values.get("hidden", (512, 256)))
    return TrainConfig(**values, threads=threads)


def train_method(
    study: Study,
    method: str,
    train_cfg: Mapping,
    threads: int,
    model_path: str,
    card_path: str,
    train_log_csv: str,
    card_extra: Mapping,
    log: Log = print,
) -> None:
    """Train one method on the training photo x view pairs and write its model, card and log.

    With ``val_fraction`` > 0, that share of the training items (stratified by category,
    seeded by the train seed) is held out for validation and early stopping; the card's
    ``info`` then records ``best_epoch``, ``best_val_loss`` and ``stopped_epoch``.
    """
    from .scale_model import save_model, uses_prior
    from .training import train_scale_model, write_train_log

    cfg = train_config(train_cfg, threads)
    cfg.validate()
    train_idx = study.index("train")
    val_idx = np.zeros(0, dtype=np.int64)
    if cfg.val_fraction > 0:
        fit_rows, val_rows = split_validation(study.photos.iloc[train_idx], cfg.val_fraction, cfg.seed)
        train_idx, val_idx = train_idx[fit_rows], train_idx[val_rows]
        n_items = study.photos.item_id.iloc[val_idx].nunique()
        log(f"{method}: {n_items} training items ({len(val_idx)} photos) held out for validation")
        if not len(val_idx):
            log(f"{method}: val_fraction {cfg.val_fraction} holds out no item; training without validation")
    log(f"{method}: {len(train_idx)} training photos x {study.data.n_views} views, d = {study.data.feat_dim}")
    priors = None
    if uses_prior(method):
        if study.priors is None:
            raise InputError(f"{method}: the study has no training items to take category priors from")
        priors = study.priors
    data = with_prior_cue(study.data, study.photos.category, priors) if priors is not None else study.data
    model, history = train_scale_model(data, train_idx, method, cfg, log=log, val_idx=val_idx, priors=priors)
    if model.info["best_epoch"] is not None:
        log(
            f"{method}: best val_loss {model.info['best_val_loss']:.4f} at epoch {model.info['best_epoch']}, "
            f"stopped at epoch {model.info['stopped_epoch']}"
        )
    save_model(model, model_path)
    write_train_log(history, train_log_csv)
    write_json(card_path, {"method": method, **dict(card_extra), "info": model.info})


def with_prior_cue(data, categories, priors):
    """The study's pairs with log V_prior(category) appended to each photo's cues.

    A prior-relative model predicts log(V / V_prior); with the prior itself as a cue, a food
    that is small for its category (a small coin-scaled area for a large prior) is a linear
    read-out rather than a category lookup the network must learn from 75 items.
    """
    import dataclasses

    column = np.log(priors.lookup(np.asarray(categories).astype(str))).astype(np.float32)[:, None]
    return dataclasses.replace(data, geom=np.hstack([np.asarray(data.geom, np.float32), column]))


def predict_method(study: Study, model_path: str, view_idx: np.ndarray, out_csv: str, log: Log = print) -> pd.DataFrame:
    """Predict every test photo (the headline frame is flagged) and write the predictions table.

    V_est_ml is v_hat x V_recon, v_hat itself for ``image_direct``, and v_hat x V_prior for
    the prior-relative methods, whose table gains a ``V_prior`` column: the category prior
    stored in the model at training (never the study's own volumes).
    """
    from .baselines import write_predictions
    from .scale_model import load_model, predict_scale, uses_prior

    model = load_model(model_path)
    test_idx = study.index("test")
    if test_idx.size == 0:
        raise InputError("no test photos to predict")
    data = study.data
    if uses_prior(model.method):
        data = with_prior_cue(data, study.photos.category, model.priors)
    v_hat, v_std = predict_scale(model, data, test_idx, view_idx)
    rows = study.photos.iloc[test_idx]
    direct = model.method == "image_direct"
    v_recon = np.full(len(rows), np.nan) if direct else rows.V_recon.to_numpy(dtype=float)
    if direct:
        v_est = v_hat
    elif uses_prior(model.method):
        v_prior = model.priors.lookup(rows.category.astype(str))
        v_est = v_hat * v_prior
    else:
        v_est = v_hat * v_recon
    predictions = pd.DataFrame(
        {
            "item_id": rows.item_id.to_numpy(),
            "frame_id": rows.frame_id.to_numpy(),
            "category": rows.category.to_numpy(),
            "v_hat": v_hat,
            "v_std": v_std,
            "V_recon": v_recon,
            "V_est_ml": v_est,
            "gt_volume_ml": rows.gt_volume_ml.to_numpy(dtype=float),
            "headline": rows.headline.to_numpy(),
            "pair_frame": rows.pair_frame.to_numpy(),
        }
    )
    if uses_prior(model.method):
        predictions["V_prior"] = v_prior
    write_predictions(out_csv, predictions)
    head = predictions[predictions.headline]
    ape = np.abs(head.V_est_ml - head.gt_volume_ml) / head.gt_volume_ml
    log(f"{model.method}: {len(head)} test items, headline MAPE {100 * ape.mean():.1f}% over m = {len(view_idx)} views")
    return predictions



# --------------------------------------------------------------------------- baselines / meshes


def run_baseline(
    method: str, items_csv: str, frames_csv: str, sidecar_paths: Sequence[str], recon_frames_setting, seed: int,
    out_csv: str, log: Log = print, *, mask_paths: Sequence[str] = (), foods_table: str = "", references_table: str = "",
) -> pd.DataFrame:
    """A non-learned baseline's predictions for every test photo (headline frame flagged).

    ``mask_paths`` (food masks) feed the coin methods; ``foods_table`` typical_portion;
    ``references_table`` says which reference objects are coins.
    """
    from . import baselines

    items, frames = load_sheets(items_csv, frames_csv, recon_frames_setting, seed)
    test = frames[frames.split == "test"]
    if method == "dataset_mean":
        predictions = baselines.dataset_mean(items, test, seed)
    elif method == "category_mean":
        predictions = baselines.category_mean(items, test, seed)
    elif method == "typical_portion":
        from .foods import load_foods

        predictions = baselines.typical_portion(items, test, load_foods(foods_table), seed, log=log)
    elif method in ("coin_prior", "coin_ridge"):
        from .references import load_references

        kinds = {name: ref.kind for name, ref in load_references(references_table).items()}
        masks = {_key_from_path(p): p for p in mask_paths}
        study = baselines.reference_study(items, frames, masks, kinds, "coin", method, log=log)
        if method == "coin_prior":
            predictions = baselines.coin_prior(study, seed=seed)
        else:
            predictions = baselines.coin_ridge(study, seed=seed, log=log)
    elif method.startswith("plate_prior_"):
        sidecars = {_key_from_path(p): read_json(p) for p in sidecar_paths}
        predictions = baselines.plate_prior_predictions(
            items, frames, sidecars, method.removeprefix("plate_prior_"), seed=seed, log=log
        )
    else:
        raise InputError(f"unknown baseline {method!r}")
    baselines.write_predictions(out_csv, predictions)
    log(f"{method}: {len(predictions)} test photos")
    return predictions


def write_real_scale_meshes(predictions_csv: str, mesh_paths: Sequence[str], out_paths: Sequence[str], log: Log = print):
    """Scale each test item's headline reconstruction by cbrt(v_hat) into metres; check V_est is kept."""
    from .scale_model import write_real_scale_mesh

    predictions = pd.read_csv(predictions_csv, dtype={"item_id": str, "frame_id": str})
    headline = predictions[predictions.headline.astype(bool)].set_index("item_id")
    for mesh_path, out_path in zip(mesh_paths, out_paths):
        item = Path(out_path).stem
        if item not in headline.index:
            raise InputError(f"no headline prediction for this item in {predictions_csv}", item=item, path=predictions_csv)
        row = headline.loc[item]
        volume_ml = write_real_scale_mesh(mesh_path, float(row.v_hat), out_path)
        if abs(volume_ml - row.V_est_ml) > 0.005 * row.V_est_ml:
            raise InputError(f"scaled mesh holds {volume_ml:.2f} mL but V_est is {row.V_est_ml:.2f} mL", path=out_path, item=item)
        log(f"{item}: {volume_ml:.1f} mL real-scale mesh -> {out_path}")


# --------------------------------------------------------------------------- evaluation


def _prediction_keys(path: str) -> tuple[str, str, str]:
    """(method, encoder, recon) from ``results/predictions/{encoder}/{recon}/{method}.csv`` or ``.../baselines/{method}.csv``."""
    p = Path(path)
    if p.parent.name == "baselines":
        return p.stem, "", ""
    return p.stem, p.parent.parent.name, p.parent.name


def load_all_predictions(prediction_paths: Sequence[str]) -> pd.DataFrame:
    from .metrics import load_predictions

    frames = [load_predictions(path, *_prediction_keys(path)) for path in prediction_paths]
    return pd.concat(frames, ignore_index=True)


def failed_items(items: pd.DataFrame, excluded: pd.DataFrame, predictions: pd.DataFrame) -> pd.DataFrame:
    """One row per item missing from the metrics: excluded by its input checks, or test items with no prediction."""
    columns = ["item_id", "category", "split", "stage", "path", "reason"]
    rows = [
        {"item_id": item, "category": group.category.iloc[0], "split": group.split.iloc[0], "stage": "check_item",
         "path": "; ".join(group.path), "reason": "; ".join(group.reason)}
        for item, group in excluded.groupby("item_id", sort=True)
    ]
    test_items = items[items.split == "test"]
    for _, row in test_items[~test_items.item_id.isin(set(predictions.item_id))].iterrows():
        rows.append({"item_id": row.item_id, "category": row.category, "split": "test", "stage": "predict",
                     "path": "", "reason": "no predictions (failed upstream)"})
    return pd.DataFrame(rows, columns=columns)


def evaluate_all(
    items_csv: str,
    excluded_csv: str,
    prediction_paths: Sequence[str],
    view_ablation_paths: Sequence[str],
    outputs: Mapping[str, str],
    main_encoder: str,
    main_recon: str,
    log: Log = print,
    datasets: Mapping[str, str] | None = None,
    notes: Sequence[str] = (),
) -> pd.DataFrame:
    """Write metrics.csv and every breakdown / ablation table; returns the headline table.

    ``datasets`` (``train_dataset``, ``test_dataset``) become columns of metrics.csv; ``notes``
    (e.g. methods left out for the dataset) go to the log.
    """
    from .io import write_csv
    from .metrics import ablation_table, load_predictions, metrics_table

    for note in notes:
        log(f"note: {note}")
    items = pd.read_csv(items_csv, dtype={"item_id": str, "food_code": str})
    predictions = load_all_predictions(prediction_paths)
    headline = metrics_table(predictions, items)
    write_csv(outputs["metrics"], headline.assign(**dict(datasets or {})))
    write_csv(outputs["all_frames"], metrics_table(predictions, items, all_frames=True))
    write_csv(outputs["per_photo"], metrics_table(predictions, items, per_photo=True))
    write_csv(outputs["by_size"], metrics_table(predictions, items, group_cols=("size_bucket",)))
    write_csv(outputs["by_category"], metrics_table(predictions, items, group_cols=("category",)))

    views = {}
    for path in view_ablation_paths:
        m = Path(path).stem.rsplit("_m", 1)[1]
        views[f"m={m}"] = metrics_table(load_predictions(path, "pairwise", main_encoder, main_recon), items)
    write_csv(outputs["ablation_views"], ablation_table(views, "views"))

    def pick(rows: pd.DataFrame) -> dict[str, pd.DataFrame]:
        return {f"{r.method}/{r.encoder or '-'}/{r.recon or '-'}": headline.loc[[i]] for i, r in rows.iterrows()}

    learned = headline[headline.encoder != ""]
    main = learned[(learned.encoder == main_encoder) & (learned.recon == main_recon)]
    inputs = main[main.method.isin(["image_only", "render_only", "pairwise"])]
    encoders = learned[(learned.method == "pairwise") & (learned.recon == main_recon)]
    recons = learned[(learned.method == "pairwise") & (learned.encoder == main_encoder)]
    for key, rows in (("ablation_inputs", inputs), ("ablation_encoders", encoders), ("ablation_recon", recons)):
        write_csv(outputs[key], ablation_table(pick(rows), key.removeprefix("ablation_")) if len(rows) else pd.DataFrame())

    failed = failed_items(items, pd.read_csv(excluded_csv, dtype=str, keep_default_na=False), predictions)
    write_csv(outputs["failed"], failed)
    if len(failed):
        log(f"{len(failed)} item(s) left out of the metrics (see {outputs['failed']}): {', '.join(failed.item_id)}")
    log(headline[["method", "encoder", "recon", "n_items", "MAE_ml", "MAPE_pct", "R2"]].to_string(index=False))
    return headline


def make_plots(
    frames_csv: str,
    prediction_paths: Sequence[str],
    train_log_paths: Sequence[str],
    photo_paths: Mapping[str, str],
    contact_paths: Mapping[str, str],
    outputs: Mapping[str, str],
    main_encoder: str,
    main_recon: str,
) -> None:
    """Every figure of the report, from the predictions and training logs."""
    from . import plots

    predictions = load_all_predictions(prediction_paths)
    main = predictions[(predictions.encoder == "") | ((predictions.encoder == main_encoder) & (predictions.recon == main_recon))]
    by_method = {method: rows for method, rows in main.groupby("method", sort=False)}
    frames = pd.read_csv(frames_csv, dtype={"item_id": str, "frame_id": str})
    plots.plot_est_vs_gt(by_method, outputs["est_vs_gt"])
    plots.plot_size_buckets(by_method, outputs["size_buckets"])
    histories = {Path(p).parent.name: pd.read_csv(p) for p in train_log_paths}
    plots.plot_loss_curves(histories, outputs["loss_curves"])
    plate_methods = ("plate_prior_nominal", "plate_prior_true", "pairwise", "pairwise_geom")
    plots.plot_error_vs_plate({m: by_method[m] for m in plate_methods if m in by_method}, frames, outputs["plate"])
    best_method = "pairwise" if "pairwise" in by_method else next(iter(by_method))
    plots.contact_sheet_best_worst(by_method[best_method], photo_paths, contact_paths, outputs["best_worst"])
