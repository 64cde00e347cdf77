"""The train step: the training loop of the Real-Scale Module, with its config and log table
(the plots job draws the curves), and the train job that fits one method on a study.

Defaults follow the paper (Vinod et al., "Size Matters"): Adam, 300 epochs,
batch size 64, learning rate 1e-4, StepLR x0.7 every 10 epochs, normalized L1 loss,
no early stopping. Regularisation for small datasets is opt-in: validation items
with early stopping (``patience``), best-epoch weights (``restore_best``), Gaussian
feature noise (``feature_noise``), ``weight_decay`` and ``dropout``.
"""

from __future__ import annotations

import math
import os
import random
import time
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Callable, Mapping

import numpy as np
import pandas as pd
import torch

from .cues import CUE_SETS, cues_left_out, with_cues_only, with_prior_cue
from .errors import ConfigError, InputError
from .folds import split_validation
from .io import cell_text, write_csv, write_json
from .optim import Adam, EarlyStopping
from .priors import CategoryPriors, prior_volumes
from .references import GEOM_CUE_NAMES
from .scale_model import (
    FeatureTables,
    PairData,
    ScaleEnsemble,
    ScaleMLP,
    ScaleModel,
    check_method,
    check_targets,
    feature_standardization,
    input_dim,
    log_bounds_from_targets,
    normalized_l1,
    predict_with_tables,
    save_model,
    uses_geom,
    uses_prior,
)
from .seeding import stable_seed
from .method_study import Study

#: Aim for about this many log lines when ``log_every`` is 0 (auto).
AUTO_LOG_LINES = 50


@dataclass
class TrainConfig:
    """Training settings; the defaults are the paper's (Adam + StepLR)."""

    epochs: int = 300
    batch_size: int = 64
    lr: float = 1e-4
    step_size: int = 10  # epochs between learning-rate decays
    gamma: float = 0.7  # learning-rate factor per decay
    hidden: tuple[int, int] = (512, 256)
    dropout: float = 0.0
    margin: float = math.log(2.0)  # widening of the log-target range each side (natural log)
    geom_width: int = 32  # width of the geometric-cue branch (GEOM_METHODS only)
    weight_decay: float = 0.0  # Adam L2 penalty
    val_fraction: float = 0.0  # share of training items held out for validation (0: none)
    patience: int = 0  # epochs without a val improvement before stopping; 0: never stop early
    restore_best: bool = True  # with validation photos, keep the weights of the best-val epoch
    feature_noise: float = 0.0  # std of Gaussian noise on the standardized features, training only
    cues: tuple[str, ...] | None = None  # the geometric cues a GEOM_METHODS model sees; None: all (CUE_SETS: named ones)
    seed: int = 0
    ensemble: int = 1  # networks trained with seeds seed, seed + 1, ...; predictions average their log v
    threads: int = 1  # torch CPU threads during training
    device: str = "auto"  # "auto": cuda if available, else cpu
    log_every: int = 0  # epochs between log lines; 0: about AUTO_LOG_LINES lines in all

    def validate(self) -> None:
        positive_ints = {
            "epochs": self.epochs,
            "batch_size": self.batch_size,
            "step_size": self.step_size,
            "threads": self.threads,
            "geom_width": self.geom_width,
            "ensemble": self.ensemble,
        }
        for key, value in positive_ints.items():
            if int(value) != value or value < 1:
                raise ConfigError(f"{key}: must be a positive integer, got {value!r}")
        if not self.lr > 0:
            raise ConfigError(f"lr: must be > 0, got {self.lr}")
        if not 0 < self.gamma <= 1:
            raise ConfigError(f"gamma: must be in (0, 1], got {self.gamma}")
        if len(self.hidden) != 2 or min(self.hidden) < 1:
            raise ConfigError(f"hidden: two positive layer widths expected, got {self.hidden!r}")
        if not 0 <= self.dropout < 1:
            raise ConfigError(f"dropout: must be in [0, 1), got {self.dropout}")
        if not self.margin > 0:
            raise ConfigError(f"margin: must be > 0, got {self.margin}")
        if self.weight_decay < 0:
            raise ConfigError(f"weight_decay: must be >= 0, got {self.weight_decay}")
        if self.log_every < 0:
            raise ConfigError(f"log_every: must be >= 0, got {self.log_every}")
        if not 0 <= self.val_fraction < 1:
            raise ConfigError(f"val_fraction: must be in [0, 1), got {self.val_fraction}")
        if int(self.patience) != self.patience or self.patience < 0:
            raise ConfigError(f"patience: must be an integer >= 0, got {self.patience!r}")
        if not isinstance(self.restore_best, bool):
            raise ConfigError(f"restore_best: must be true or false, got {self.restore_best!r}")
        if not self.feature_noise >= 0:
            raise ConfigError(f"feature_noise: must be >= 0, got {self.feature_noise}")
        unknown = sorted(set(self.cues or ()) - set(GEOM_CUE_NAMES))
        if unknown or self.cues == ():
            raise ConfigError(
                f"cues: {unknown or 'an empty list'} is not a list of cue names; "
                f"use 'all' or names from {', '.join(GEOM_CUE_NAMES)}"
            )
        resolve_device(self.device)


def set_seed(seed: int) -> None:
    """Seed python, numpy and torch; on a GPU also make torch deterministic.

    The CPU kernels the scale model uses (linear, ReLU, dropout, Adam) are deterministic
    already, and the switch costs some 3 s per process: it imports torch's compiler.
    """
    random.seed(seed)
    np.random.seed(seed % (2**32))
    torch.manual_seed(seed)
    if torch.cuda.is_available():
        torch.use_deterministic_algorithms(True, warn_only=True)


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise ConfigError(f"device: {name!r} requested but CUDA is not available")
    try:
        return torch.device(name)
    except RuntimeError as exc:
        raise ConfigError(f"device: invalid {name!r}: {exc}") from exc


def _photo_indices(idx, n_photos: int, what: str) -> np.ndarray:
    idx = np.asarray(idx if idx is not None else [], dtype=np.int64).reshape(-1)
    if idx.size and (idx.min() < 0 or idx.max() >= n_photos):
        raise InputError(f"{what} points outside the {n_photos} photos")
    return idx


def train_scale_model(
    data: PairData,
    train_idx,
    method: str,
    cfg: TrainConfig | None = None,
    log: Callable[[str], None] = print,
    val_idx=None,
    priors: CategoryPriors | None = None,
) -> tuple[ScaleModel, list[dict]]:
    """Train the Real-Scale Module on every (training photo, render view) pair.

    Photo-only methods (image_only, image_direct) use the same pair count, the
    render view being ignored, so every method gets the same number of steps.
    With ``val_idx`` photos, training stops after ``cfg.patience`` epochs without a
    better validation loss (never, for patience 0) and, with ``cfg.restore_best``,
    returns the weights of the best-validation epoch. ``priors`` (required by the
    prior-relative methods, whose targets are V_gt / V_prior) are stored in the model.
    Returns (model, history); history rows hold epoch, train_loss, val_loss
    (normalized L1 of the view-averaged v_hat per validation photo; NaN without
    ``val_idx``), lr and seconds, one row per epoch trained. With ``cfg.ensemble`` K > 1 the
    model is a :class:`ScaleEnsemble` of K networks fitted in turn with seeds ``cfg.seed`` + 0 ..
    K - 1 (member 0 is the single model of ``cfg.seed``), and history rows carry their ``member``.
    """
    cfg = cfg or TrainConfig()
    train_idx, val_idx, target = _checked_inputs(data, train_idx, val_idx, method, cfg, priors)
    device = resolve_device(cfg.device)
    previous_threads = torch.get_num_threads()
    torch.set_num_threads(cfg.threads)
    try:
        log_bounds = log_bounds_from_targets(target[train_idx], cfg.margin)
        standardization = feature_standardization(data, method, train_idx)
        tables = FeatureTables(data, method, device)
        fits = []
        for member in range(cfg.ensemble):
            member_cfg = replace(cfg, seed=cfg.seed + member)
            set_seed(member_cfg.seed)  # also turns on torch deterministic algorithms
            # Built right after the seed: the weights' initialisation draws from it.
            model = _new_model(data, method, cfg, log_bounds, standardization, device, priors)
            if cfg.ensemble > 1:
                log(f"ensemble member {member + 1}/{cfg.ensemble} (seed {member_cfg.seed})")
            history, stopper = _fit(model, tables, target, train_idx, val_idx, member_cfg, device, log)
            fit = {"seed": member_cfg.seed, "final_train_loss": history[-1]["train_loss"], **_stop_info(stopper, history, cfg)}
            fits.append((model, history, fit))
        model, history, summary = _one_model(fits, cfg)
        model.info = _model_info(model, data, train_idx, val_idx, log_bounds, summary)
        model.net.eval()
        return model, history
    finally:
        torch.set_num_threads(previous_threads)


def _checked_inputs(data: PairData, train_idx, val_idx, method: str, cfg: TrainConfig, priors):
    """(train_idx, val_idx, float64 targets), once the config, the photos and their targets are valid."""
    cfg.validate()
    check_method(method)
    train_idx = _photo_indices(train_idx, data.n_photos, "train_idx")
    val_idx = _photo_indices(val_idx, data.n_photos, "val_idx")
    if train_idx.size == 0:
        raise InputError(f"empty training set: no training photos for method {method!r}")
    data.validate(method, np.concatenate([train_idx, val_idx]))
    target = np.asarray(data.target, dtype=np.float64)
    check_targets(target[train_idx], train_idx)
    check_targets(target[val_idx], val_idx)
    if uses_prior(method) and priors is None:
        raise InputError(f"method {method!r} predicts relative to prior volumes; pass the training priors")
    return train_idx, val_idx, target


def _new_model(data: PairData, method: str, cfg: TrainConfig, log_bounds, standardization, device, priors) -> ScaleModel:
    """An untrained network for ``method``, standardized on the training photos, on ``device``."""
    geom_dim = data.geom_dim if uses_geom(method) else 0
    net = ScaleMLP(
        input_dim(method, data.feat_dim),
        tuple(cfg.hidden),
        *log_bounds,
        dropout=cfg.dropout,
        geom_dim=geom_dim,
        geom_width=cfg.geom_width,
    )
    net.set_standardization(*standardization)
    net.to(device)
    return ScaleModel(
        net=net,
        method=method,
        feat_dim=data.feat_dim,
        geom_dim=geom_dim,
        config={**asdict(cfg), "hidden": list(cfg.hidden)},
        priors=priors if uses_prior(method) else None,
    )


def _one_model(fits: list[tuple[ScaleModel, list[dict], dict]], cfg: TrainConfig):
    """(model, history, fit summary) of the fitted members: the one member, or their ensemble."""
    model, history, fit = fits[0]
    summary = {key: value for key, value in fit.items() if key != "seed"}
    if cfg.ensemble > 1:
        # Each member's own fit; the ensemble has no single loss curve or best epoch.
        members = [member_fit for _, _, member_fit in fits]
        model = replace(model, net=ScaleEnsemble([member.net for member, _, _ in fits]))
        history = [{**row, "member": k} for k, (_, rows, _) in enumerate(fits) for row in rows]
        summary = {
            "final_train_loss": float(np.mean([m["final_train_loss"] for m in members])),
            "best_epoch": None, "best_val_loss": None, "stopped_epoch": None, "restored_best": False,
            "members": members,
        }
    return model, history, summary


def _model_info(model: ScaleModel, data: PairData, train_idx, val_idx, log_bounds, summary: dict) -> dict:
    """The trained model's ``info``: what it was trained on and how the fit went."""
    final_train_loss = summary.pop("final_train_loss")
    info = {
        "n_train_photos": int(train_idx.size),
        "n_train_pairs": int(train_idx.size * data.n_views),
        "n_val_photos": int(val_idx.size),
        "n_views": data.n_views,
        "final_train_loss": final_train_loss,
        "log_bounds": list(log_bounds),
        **summary,
    }
    if model.priors is not None:
        categories = getattr(model.priors, "categories", model.priors)  # a ReferencePriors' fallback
        info["category_priors_ml"] = dict(categories.by_category)
    return info


def _stop_info(stopper: EarlyStopping, history: list[dict], cfg: TrainConfig) -> dict:
    # null without validation photos; stopped_epoch is the last epoch trained.
    return {
        "best_epoch": stopper.best_epoch or None,
        "best_val_loss": stopper.best_loss if stopper.best_epoch else None,
        "stopped_epoch": len(history),
        "restored_best": bool(stopper.best_epoch and cfg.restore_best),
    }


@dataclass
class _Pairs:
    """The training (photo, view) pairs as tensors on the device, and an epoch's batches."""

    photo: torch.Tensor  # photo row per pair
    row: torch.Tensor  # render row per pair
    target: torch.Tensor  # float32 target per pair
    batch_size: int
    starts: range  # first pair of each batch
    weights: torch.Tensor  # float64 pairs per batch, for the pair-mean epoch loss
    device: torch.device

    @classmethod
    def of(cls, tables: FeatureTables, target: np.ndarray, train_idx: np.ndarray, batch_size: int, device) -> _Pairs:
        n_views = tables.n_views
        n_pairs = train_idx.size * n_views
        photo = torch.as_tensor(np.repeat(train_idx, n_views), device=device)
        view = torch.as_tensor(np.tile(np.arange(n_views), train_idx.size), device=device)
        starts = range(0, n_pairs, batch_size)
        return cls(
            photo=photo,
            row=tables.render_rows(photo, view),
            target=torch.as_tensor(target[np.repeat(train_idx, n_views)], dtype=torch.float32, device=device),
            batch_size=batch_size,
            starts=starts,
            weights=torch.tensor([min(batch_size, n_pairs - s) for s in starts], dtype=torch.float64, device=device),
            device=device,
        )

    def __len__(self) -> int:
        return len(self.photo)


@dataclass
class _FeatureNoise:
    """Gaussian feature augmentation of std ``feature_noise`` in standardized units."""

    std: torch.Tensor  # in raw units: feature_noise / feat_scale
    generator: torch.Generator
    device: torch.device

    @classmethod
    def of(cls, cfg: TrainConfig, net: ScaleMLP, device) -> _FeatureNoise | None:
        if not cfg.feature_noise > 0:
            return None
        generator = torch.Generator(device=device).manual_seed(stable_seed(cfg.seed, "feature_noise"))
        return cls(std=cfg.feature_noise / net.feat_scale, generator=generator, device=device)

    def added_to(self, feats: torch.Tensor) -> torch.Tensor:
        noise = torch.randn(feats.shape, generator=self.generator, device=self.device, dtype=feats.dtype)
        return feats + noise * self.std


def _fit(
    model: ScaleModel,
    tables: FeatureTables,
    target: np.ndarray,
    train_idx: np.ndarray,
    val_idx: np.ndarray,
    cfg: TrainConfig,
    device: torch.device,
    log: Callable[[str], None],
) -> tuple[list[dict], EarlyStopping]:
    """Run the epochs; returns the per-epoch history and the validation tracker.

    Leaves ``model.net`` with the best-validation weights when there are validation
    photos and ``cfg.restore_best`` holds, else with the last epoch's.
    """
    net = model.net
    pairs = _Pairs.of(tables, target, train_idx, cfg.batch_size, device)
    optimizer = Adam(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay, step_size=cfg.step_size, gamma=cfg.gamma)
    shuffle = torch.Generator().manual_seed(stable_seed(cfg.seed, "shuffle"))
    stopper = EarlyStopping(patience=int(cfg.patience) if val_idx.size else 0)
    best_state = None
    noise = _FeatureNoise.of(cfg, net, device)
    if cfg.patience and not val_idx.size:
        log(f"patience {cfg.patience} ignored: no validation photos, so training runs all {cfg.epochs} epochs")
    log(
        f"training {model.method}: {train_idx.size} photos x {tables.n_views} views = {len(pairs)} pairs, "
        f"{sum(p.numel() for p in net.parameters())} parameters, device {device}"
    )
    history = []
    for epoch in range(1, cfg.epochs + 1):
        started = time.perf_counter()
        lr = optimizer.lr
        train_loss = _train_epoch(net, tables, pairs, optimizer, shuffle, noise)
        if not math.isfinite(train_loss):
            raise RuntimeError(
                f"training {model.method}: loss became {train_loss} at epoch {epoch} (lr {lr:g}); "
                "lower the learning rate or check the features"
            )
        val_loss = _validation_loss(model, tables, target, val_idx)
        if val_idx.size and stopper.update(epoch, val_loss) and cfg.restore_best:
            best_state = {k: v.detach().clone() for k, v in net.state_dict().items()}
        history.append(
            {"epoch": epoch, "train_loss": train_loss, "val_loss": val_loss, "lr": lr, "seconds": time.perf_counter() - started}
        )
        stopping = stopper.should_stop(epoch)
        _log_epoch(history[-1], cfg, val_idx.size > 0, stopping, log)
        if stopping:
            log(
                f"early stop at epoch {epoch}: no val improvement for {cfg.patience} epochs "
                f"(best {stopper.best_loss:.4f} at epoch {stopper.best_epoch})"
            )
            break
    if best_state is not None:
        net.load_state_dict(best_state)
        log(f"restored the weights of epoch {stopper.best_epoch} (val_loss {stopper.best_loss:.4f})")
    return history, stopper


def _train_epoch(net: ScaleMLP, tables: FeatureTables, pairs: _Pairs, optimizer: Adam, shuffle, noise) -> float:
    """One pass over the training pairs in shuffled batches; the pair-mean training loss."""
    net.train()
    # Shuffle the pair tables once per epoch so each batch is a slice (a view), not a gather.
    order = torch.randperm(len(pairs), generator=shuffle).to(pairs.device)
    photos, rows, targets = pairs.photo[order], pairs.row[order], pairs.target[order]
    batch_losses = []
    for start in pairs.starts:
        stop = start + pairs.batch_size
        feats, geom = tables.gather(photos[start:stop], rows[start:stop])
        if noise is not None:
            feats = noise.added_to(feats)
        loss = normalized_l1(torch.exp(net(feats, geom)), targets[start:stop])
        optimizer.zero_grad()
        loss.backward()
        optimizer.step()
        batch_losses.append(loss.detach())
    optimizer.end_epoch()
    return float((torch.stack(batch_losses).double() * pairs.weights).sum()) / len(pairs)


def _validation_loss(model: ScaleModel, tables: FeatureTables, target: np.ndarray, val_idx: np.ndarray) -> float:
    """Normalized L1 of the view-averaged v_hat over the validation photos; NaN without any."""
    if not val_idx.size:
        return float("nan")
    v_hat, _ = predict_with_tables(model, tables, val_idx)
    val_target = target[val_idx]
    return float(np.mean(np.abs(val_target - v_hat) / val_target))


def _log_epoch(row: dict, cfg: TrainConfig, validated: bool, stopping: bool, log: Callable[[str], None]) -> None:
    """Log every ``log_every`` epochs (auto: about AUTO_LOG_LINES lines), the first, the last and a stop."""
    epoch = row["epoch"]
    log_every = cfg.log_every or max(1, cfg.epochs // AUTO_LOG_LINES)
    if epoch % log_every == 0 or epoch in (1, cfg.epochs) or stopping:
        val_text = f" val_loss {row['val_loss']:.4f}" if validated else ""
        log(f"epoch {epoch}/{cfg.epochs} loss {row['train_loss']:.4f}{val_text} lr {row['lr']:.3g} {row['seconds']:.2f}s")


def write_train_log(history: list[dict], csv_path: str | os.PathLike) -> None:
    """Write the per-epoch history (epoch, train_loss, val_loss, lr, seconds, and an ensemble's
    member) as CSV, atomically."""
    columns = ["epoch", "train_loss", "val_loss", "lr", "seconds"]
    if history and "member" in history[0]:
        columns = ["member", *columns]
    write_csv(csv_path, pd.DataFrame(history, columns=columns))


# --------------------------------------------------------------------------- the train job


def train_config(train_config: Mapping, threads: int):
    known = {f.name for f in fields(TrainConfig)} - {"threads"}
    unknown = sorted(set(train_config) - known)
    if unknown:
        raise ConfigError(f"train: unknown setting(s) {unknown}; known: {', '.join(sorted(known))}")
    values = {k: v for k, v in train_config.items() if k in known}
    values["hidden"] = tuple(values.get("hidden", (512, 256)))
    cues = values.get("cues", "all")
    if cues in (None, "all"):
        values["cues"] = None
    else:
        values["cues"] = CUE_SETS.get(cues, (cues,)) if isinstance(cues, str) else tuple(cues)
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
    log: Callable[[str], None] = print,
) -> None:
    """Train one method on the training photo x view pairs and write its model, card and log.

    With ``val_fraction`` > 0, that share of the training items (stratified by category,
    seeded by the train seed) is held out for validation and early stopping; the card's
    ``info`` then records ``best_epoch``, ``best_val_loss`` and ``stopped_epoch``.
    """

    cfg = train_config(train_cfg, threads)
    cfg.validate()
    train_idx, val_idx = validation_holdout(study.photos, study.index("train"), cfg)
    if cfg.val_fraction > 0:
        n_items = study.photos.item_id.iloc[val_idx].nunique()
        log(f"{method}: {n_items} training items ({len(val_idx)} photos) held out for validation")
        if not len(val_idx):
            log(f"{method}: val_fraction {cfg.val_fraction} holds out no item; training without validation")
    log(f"{method}: {len(train_idx)} training photos x {study.data.n_views} views, d = {study.data.feat_dim}")
    if uses_prior(method) and study.priors is None:
        raise InputError(f"{method}: the study has no training items to take category priors from")
    if cfg.cues is not None and uses_geom(method):
        off = cues_left_out(cfg.cues)
        log(f"{method}: {len(off)} cue(s) switched off by train.cues: {', '.join(off) or 'none'}")
    prior_ml = study.prior_ml
    if uses_prior(method) and prior_ml is None:
        prior_ml = prior_volumes(study.priors, study.photos, study.data.geom)
    data = training_data(study.data, method, cfg, prior_ml)
    model, history = train_scale_model(data, train_idx, method, cfg, log=log, val_idx=val_idx, priors=study.priors)
    if model.info["best_epoch"] is not None:
        log(
            f"{method}: best val_loss {model.info['best_val_loss']:.4f} at epoch {model.info['best_epoch']}, "
            f"stopped at epoch {model.info['stopped_epoch']}"
        )
    save_model(model, model_path)
    write_train_log(history, train_log_csv)
    card = {"method": method, **dict(card_extra), "training_data": training_summary(study.photos.iloc[train_idx])}
    write_json(card_path, {**card, "info": model.info})


def training_data(data, method: str, cfg: TrainConfig, prior_ml: np.ndarray | None):
    """A study's pairs as ``method`` trains on them: cues outside ``cfg.cues`` switched off, and
    log V_prior appended to the cues of the prior-relative methods."""
    if cfg.cues is not None and uses_geom(method):
        data = with_cues_only(data, cfg.cues)
    if uses_prior(method):
        data = with_prior_cue(data, prior_ml)
    return data


def validation_holdout(photos: pd.DataFrame, rows: np.ndarray, cfg: TrainConfig) -> tuple[np.ndarray, np.ndarray]:
    """``rows`` split into (fit, validation) by ``cfg.val_fraction`` (no validation when 0)."""
    if cfg.val_fraction <= 0:
        return rows, np.zeros(0, dtype=np.int64)
    fit_rows, val_rows = split_validation(photos.iloc[rows], cfg.val_fraction, cfg.seed)
    return rows[fit_rows], rows[val_rows]


def training_summary(photos: pd.DataFrame) -> dict:
    """What the training photos were, for a model card: an estimate compares a user's photo to it.

    Datasets come from the photos' paths (``data/{dataset}/{item}/photos/...``); views and
    reference objects from the frame sheet, where the dataset records them.
    """
    def text(column: str) -> pd.Series:
        return photos[column].map(cell_text) if column in photos else pd.Series("", index=photos.index)

    views = text("view").replace("", "unrecorded")
    refs = text("ref_object")
    return {
        "datasets": sorted({Path(p).parts[1] for p in text("photo") if len(Path(p).parts) > 2}),
        "items": int(photos.item_id.nunique()),
        "photos": int(len(photos)),
        "categories": sorted(set(photos.category.astype(str))),
        "views": {str(k): int(v) for k, v in views.value_counts().sort_index().items()},
        "share_with_reference_object": round(float((refs != "").mean()), 4) if len(photos) else 0.0,
        "reference_objects": sorted(set(refs) - {""}),
    }
