"""The train step: the study (every photo with its features, cues and pairing), the validation
hold-out, and the training loop of the Real-Scale Module with its config and log table (the
plots job draws the curves).

Defaults follow the paper (Vinod et al., "Size Matters"): Adam, 300 epochs,
batch size 64, learning rate 1e-4, StepLR x0.7 every 10 epochs, normalized L1 loss,
no early stopping. Regularisation for small datasets is opt-in: validation items
with early stopping (``patience``), best-epoch weights (``restore_best``), Gaussian
feature noise (``feature_noise``), ``weight_decay`` and ``dropout``.
"""

from __future__ import annotations

import math
import os
import time
from dataclasses import asdict, dataclass, fields, replace
from pathlib import Path
from typing import Callable, Mapping, Sequence

import numpy as np
import pandas as pd
import torch

from .dataset import load_sheets, recon_frames
from .errors import ConfigError, InputError
from .folds import split_validation, training_item_folds
from .io import cell_text, write_csv, write_json
from .methods import TWO_VIEW_METHODS
from .priors import CategoryPriors, ReferencePriors
from .references import GEOM_CUE_NAMES
from .scale_model import (
    ML_PER_CUBIC_METRE,
    FeatureTables,
    PairData,
    ScaleEnsemble,
    ScaleMLP,
    ScaleModel,
    adapted_to,
    check_feature_stats,
    check_method,
    check_targets,
    feature_standardization,
    input_dim,
    log_bounds_from_targets,
    normalized_l1,
    predict_scale,
    predict_with_tables,
    save_model,
    scaled_volumes,
    uses_geom,
    uses_prior,
)
from .seeding import rng_for, set_seed, stable_seed
from .study import CUE_NAMES, read_study_table

#: Named sets of cues for ``train.cues`` besides "all": ``no_plate`` leaves out every plate cue
#: (synthfood's plates come in many sizes, so a model meant for real tables does without them).
CUE_SETS: dict[str, tuple[str, ...]] = {"no_plate": tuple(name for name in GEOM_CUE_NAMES if "plate" not in name)}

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


def resolve_device(name: str) -> torch.device:
    if name == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if name.startswith("cuda") and not torch.cuda.is_available():
        raise ConfigError(f"device: {name!r} requested but CUDA is not available")
    try:
        return torch.device(name)
    except RuntimeError as exc:
        raise ConfigError(f"device: invalid {name!r}: {exc}") from exc


@dataclass
class EarlyStopping:
    """The best validation loss so far, and whether ``patience`` epochs have passed without beating it.

    Only a strictly lower, finite loss is an improvement; ``patience`` 0 never stops.
    """

    patience: int = 0
    best_loss: float = math.inf
    best_epoch: int = 0  # 0: no finite validation loss seen yet

    def update(self, epoch: int, loss: float) -> bool:
        """Record ``epoch``'s validation loss; True when it is the new best."""
        if math.isfinite(loss) and loss < self.best_loss:
            self.best_loss, self.best_epoch = float(loss), int(epoch)
            return True
        return False

    def should_stop(self, epoch: int) -> bool:
        return self.patience > 0 and self.best_epoch > 0 and epoch - self.best_epoch >= self.patience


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

    device = resolve_device(cfg.device)
    previous_threads = torch.get_num_threads()
    torch.set_num_threads(cfg.threads)
    try:
        log_lo, log_hi = log_bounds_from_targets(target[train_idx], cfg.margin)
        geom_dim = data.geom_dim if uses_geom(method) else 0
        standardization = feature_standardization(data, method, train_idx)
        tables = FeatureTables(data, method, device)
        fits = []
        for member in range(cfg.ensemble):
            member_cfg = replace(cfg, seed=cfg.seed + member)
            set_seed(member_cfg.seed)  # also turns on torch deterministic algorithms
            net = ScaleMLP(
                input_dim(method, data.feat_dim),
                tuple(cfg.hidden),
                log_lo,
                log_hi,
                dropout=cfg.dropout,
                geom_dim=geom_dim,
                geom_width=cfg.geom_width,
            )
            net.set_standardization(*standardization)
            net.to(device)
            model = ScaleModel(
                net=net,
                method=method,
                feat_dim=data.feat_dim,
                geom_dim=geom_dim,
                config={**asdict(cfg), "hidden": list(cfg.hidden)},
                priors=priors if uses_prior(method) else None,
            )
            if cfg.ensemble > 1:
                log(f"ensemble member {member + 1}/{cfg.ensemble} (seed {member_cfg.seed})")
            history, stopper = _fit(model, tables, target, train_idx, val_idx, member_cfg, device, log)
            fit = {"seed": member_cfg.seed, "final_train_loss": history[-1]["train_loss"], **_stop_info(stopper, history, cfg)}
            fits.append((model, history, fit))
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
        final_train_loss = summary.pop("final_train_loss")
        model.info = {
            "n_train_photos": int(train_idx.size),
            "n_train_pairs": int(train_idx.size * data.n_views),
            "n_val_photos": int(val_idx.size),
            "n_views": data.n_views,
            "final_train_loss": final_train_loss,
            "log_bounds": [log_lo, log_hi],
            **summary,
        }
        if model.priors is not None:
            categories = getattr(model.priors, "categories", model.priors)  # a ReferencePriors' fallback
            model.info["category_priors_ml"] = dict(categories.by_category)
        model.net.eval()
        return model, history
    finally:
        torch.set_num_threads(previous_threads)


def _stop_info(stopper: EarlyStopping, history: list[dict], cfg: TrainConfig) -> dict:
    # null without validation photos; stopped_epoch is the last epoch trained.
    return {
        "best_epoch": stopper.best_epoch or None,
        "best_val_loss": stopper.best_loss if stopper.best_epoch else None,
        "stopped_epoch": len(history),
        "restored_best": bool(stopper.best_epoch and cfg.restore_best),
    }


class Adam:
    """Adam with L2 weight decay and a StepLR schedule: ``torch.optim.Adam(fused=True)``'s update
    and StepLR's decay, step for step.

    Written out because every torch.optim optimizer imports torch's compiler when it is
    built, some 3 s per training process, more than the whole fit takes on a small dataset.
    The fused kernel updates each parameter in one pass; the single-tensor update makes seven
    over 1.4 M weights and took some 30% of a fit on the CPU.
    """

    def __init__(self, params, lr: float, weight_decay: float = 0.0, betas=(0.9, 0.999), eps: float = 1e-8,
                 step_size: int = 1, gamma: float = 1.0):
        self.params = [p for p in params if p.requires_grad]
        self.lr, self.weight_decay, self.betas, self.eps = lr, weight_decay, betas, eps
        self.step_size, self.gamma = step_size, gamma
        self.epochs = 0
        self.exp_avg = [torch.zeros_like(p) for p in self.params]
        self.exp_avg_sq = [torch.zeros_like(p) for p in self.params]
        # One step count per parameter, as a float tensor on its device: what the kernel reads.
        self.state_steps = [torch.zeros((), dtype=torch.float32, device=p.device) for p in self.params]

    def zero_grad(self) -> None:
        for param in self.params:
            param.grad = None

    @torch.no_grad()
    def step(self) -> None:
        live = [k for k, param in enumerate(self.params) if param.grad is not None]
        steps = [self.state_steps[k] for k in live]
        for step in steps:
            step.add_(1)
        beta1, beta2 = self.betas
        torch._fused_adam_(
            [self.params[k] for k in live],
            [self.params[k].grad for k in live],
            [self.exp_avg[k] for k in live],
            [self.exp_avg_sq[k] for k in live],
            [],
            steps,
            lr=self.lr,
            beta1=beta1,
            beta2=beta2,
            weight_decay=self.weight_decay,
            eps=self.eps,
            amsgrad=False,
            maximize=False,
        )

    def end_epoch(self) -> None:
        """StepLR: the learning rate times gamma every ``step_size`` epochs (multiplied, as StepLR does)."""
        self.epochs += 1
        if self.epochs % self.step_size == 0:
            self.lr *= self.gamma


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
    n_views = tables.n_views
    n_pairs = train_idx.size * n_views
    pair_photo = torch.as_tensor(np.repeat(train_idx, n_views), device=device)
    pair_view = torch.as_tensor(np.tile(np.arange(n_views), train_idx.size), device=device)
    pair_row = tables.render_rows(pair_photo, pair_view)
    pair_target = torch.as_tensor(target[np.repeat(train_idx, n_views)], dtype=torch.float32, device=device)
    starts = range(0, n_pairs, cfg.batch_size)
    batch_sizes = torch.tensor(
        [min(cfg.batch_size, n_pairs - s) for s in starts], dtype=torch.float64, device=device
    )  # weights for the pair-mean epoch loss
    optimizer = Adam(net.parameters(), lr=cfg.lr, weight_decay=cfg.weight_decay, step_size=cfg.step_size, gamma=cfg.gamma)
    shuffle = torch.Generator().manual_seed(stable_seed(cfg.seed, "shuffle"))
    log_every = cfg.log_every or max(1, cfg.epochs // AUTO_LOG_LINES)
    val_target = target[val_idx]
    stopper = EarlyStopping(patience=int(cfg.patience) if val_idx.size else 0)
    best_state = None
    # Noise of std feature_noise in standardized units is feature_noise / feat_scale in raw units.
    noise_std = noise_gen = None
    if cfg.feature_noise > 0:
        noise_std = cfg.feature_noise / net.feat_scale
        noise_gen = torch.Generator(device=device).manual_seed(stable_seed(cfg.seed, "feature_noise"))
    if cfg.patience and not val_idx.size:
        log(f"patience {cfg.patience} ignored: no validation photos, so training runs all {cfg.epochs} epochs")
    log(
        f"training {model.method}: {train_idx.size} photos x {n_views} views = {n_pairs} pairs, "
        f"{sum(p.numel() for p in net.parameters())} parameters, device {device}"
    )
    history = []
    for epoch in range(1, cfg.epochs + 1):
        started = time.perf_counter()
        lr = optimizer.lr
        net.train()
        # Shuffle the pair tables once per epoch so each batch is a slice (a view), not a gather.
        order = torch.randperm(n_pairs, generator=shuffle).to(device)
        photos, rows, targets = pair_photo[order], pair_row[order], pair_target[order]
        batch_losses = []
        for start in starts:
            stop = start + cfg.batch_size
            feats, geom = tables.gather(photos[start:stop], rows[start:stop])
            if noise_std is not None:  # feature augmentation, in standardized units
                noise = torch.randn(feats.shape, generator=noise_gen, device=device, dtype=feats.dtype)
                feats = feats + noise * noise_std
            loss = normalized_l1(torch.exp(net(feats, geom)), targets[start:stop])
            optimizer.zero_grad()
            loss.backward()
            optimizer.step()
            batch_losses.append(loss.detach())
        optimizer.end_epoch()
        train_loss = float((torch.stack(batch_losses).double() * batch_sizes).sum()) / n_pairs
        if not math.isfinite(train_loss):
            raise RuntimeError(
                f"training {model.method}: loss became {train_loss} at epoch {epoch} (lr {lr:g}); "
                "lower the learning rate or check the features"
            )
        val_loss = float("nan")
        if val_idx.size:
            v_hat, _ = predict_with_tables(model, tables, val_idx)
            val_loss = float(np.mean(np.abs(val_target - v_hat) / val_target))
            if stopper.update(epoch, val_loss) and cfg.restore_best:
                best_state = {k: v.detach().clone() for k, v in net.state_dict().items()}
        seconds = time.perf_counter() - started
        history.append(
            {"epoch": epoch, "train_loss": train_loss, "val_loss": val_loss, "lr": lr, "seconds": seconds}
        )
        stopping = stopper.should_stop(epoch)
        if epoch % log_every == 0 or epoch in (1, cfg.epochs) or stopping:
            val_text = f" val_loss {val_loss:.4f}" if val_idx.size else ""
            log(f"epoch {epoch}/{cfg.epochs} loss {train_loss:.4f}{val_text} lr {lr:.3g} {seconds:.2f}s")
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


def write_train_log(history: list[dict], csv_path: str | os.PathLike) -> None:
    """Write the per-epoch history (epoch, train_loss, val_loss, lr, seconds, and an ensemble's
    member) as CSV, atomically."""
    columns = ["epoch", "train_loss", "val_loss", "lr", "seconds"]
    if history and "member" in history[0]:
        columns = ["member", *columns]
    write_csv(csv_path, pd.DataFrame(history, columns=columns))


# --------------------------------------------------------------------------- the train job


@dataclass
class Study:
    """Every photo of the dataset with its pairing, ready for the Real-Scale Module."""

    photos: pd.DataFrame  # one row per photo: item_id, frame_id, category, split, headline, pair_frame, V_recon, gt_volume_ml
    data: object  # scale_model.PairData
    priors: object = None  # CategoryPriors or ReferencePriors of the train rows (prior-relative methods only)
    prior_ml: np.ndarray | None = None  # V_prior per photo row for training (out of fold for pairwise_ref's train rows)

    def index(self, split: str, headline_only: bool = False) -> np.ndarray:
        rows = self.photos.split == split
        if headline_only:
            rows &= self.photos.headline
        return np.flatnonzero(rows.to_numpy())


def load_study(
    table_path: str,
    items_csv: str,
    frames_csv: str,
    recon_frames_setting,
    seed: int,
    method: str,
    split: str | None = None,
) -> Study:
    """The study table's rows for the sheets' photos, each paired with its item's reconstructed frame.

    ``split`` keeps only that split's photos (prediction needs no training rows).
    """
    items, frames = load_sheets(items_csv, frames_csv, recon_frames_setting, seed)
    if split is not None:
        frames = frames[frames.split == split].reset_index(drop=True)
    table = read_study_table(table_path)
    photo_rows = table.photo_rows(list(zip(frames.item_id, frames.frame_id)), table_path)
    # Every reconstructed frame of the photos' items, item by item, as the table stores them.
    item_frames = {item: sorted(group.frame_id) for item, group in frames.groupby("item_id")}
    render_keys = [
        (item, frame)
        for item in sorted(item_frames)
        for frame in recon_frames(item, item_frames[item], recon_frames_setting, seed)
    ]
    render_rows = table.render_rows(render_keys, table_path)
    render_row = {key: row for row, key in enumerate(render_keys)}
    pairs = list(zip(frames.item_id, frames.pair_frame))
    for item, frame in pairs:
        if (item, frame) not in render_row:
            raise InputError("no render features for this frame's pair (is it in the workflow's inputs?)", item=item, frame=frame)
    v_recon = dict(zip(render_keys, table.v_recon[render_rows]))
    frames["V_recon"] = [float(v_recon[key]) for key in pairs]
    frames["gt_volume_ml"] = items.loc[frames.item_id, "gt_volume_ml"].to_numpy(dtype=float)
    geom = None
    if uses_geom(method):
        width = len(CUE_NAMES) if method in TWO_VIEW_METHODS else len(GEOM_CUE_NAMES)
        geom = table.cues[photo_rows, :width]
    # Relative to priors fitted on the train rows; NaN where there are none (a test-only study,
    # whose predictions use the priors stored in the model).
    priors, prior_ml = fitted_priors(frames, method, geom, seed)
    data = PairData(
        photo_feats=table.photo_feats[photo_rows].astype(np.float32),
        render_feats=table.render_feats[render_rows].astype(np.float32),
        photo_render=np.array([render_row[key] for key in pairs], dtype=np.int64),
        target=scale_target(method, frames, prior_ml),
        geom=None if geom is None else geom.astype(np.float32),
    )
    return Study(photos=frames.reset_index(drop=True), data=data, priors=priors, prior_ml=prior_ml)


def scale_target(method: str, photos: pd.DataFrame, prior_ml: np.ndarray | None) -> np.ndarray:
    """What the model learns per photo: V_gt in mL (image_direct), V_gt / V_prior (the
    prior-relative methods) or V_gt / V_recon."""
    if method == "image_direct":
        target = photos.gt_volume_ml.to_numpy(dtype=float)
    elif uses_prior(method):
        target = photos.gt_volume_ml.to_numpy(dtype=float) / prior_ml
    else:
        target = photos.gt_volume_ml.to_numpy(dtype=float) / photos.V_recon.to_numpy(dtype=float)
    return target.astype(np.float32)


def fitted_priors(photos: pd.DataFrame, method: str, geom: np.ndarray | None, seed: int):
    """A prior-relative method's priors fitted on the ``split == "train"`` rows and V_prior per
    row (NaN without training rows); (None, None) for the other methods."""
    if not uses_prior(method):
        return None, None
    if method == "pairwise_ref":
        return reference_priors(photos, reference_metric_ml(geom), seed)
    priors = training_priors(photos)
    return priors, priors.lookup(photos.category) if priors is not None else np.full(len(photos), np.nan)


def study_of_job(inputs, params, method: str) -> Study:
    """:func:`load_study` on a train, predict or CV job's named inputs (``study``,
    ``item_sheet``, ``frame_sheet``) and params (``recon_frames``, ``seed``, optional ``split``)."""
    return load_study(
        inputs.study,
        inputs.item_sheet,
        inputs.frame_sheet,
        params.recon_frames,
        params.seed,
        method,
        split=params.get("split"),
    )


def training_priors(photos: pd.DataFrame):
    """Category priors (mL) from the ``split == "train"`` rows, one gt volume per item; None without any.

    Returns a :class:`scale_model.CategoryPriors`: per category the geometric mean of its
    training items' gt volumes, and that of all training items as the fallback.
    """
    train = photos[photos.split == "train"].drop_duplicates("item_id")
    if train.empty:
        return None
    return CategoryPriors.from_items(train.category.astype(str), train.gt_volume_ml.to_numpy(dtype=float))


#: Folds of the training items for pairwise_ref's out-of-fold priors of the training photos.
PRIOR_FOLDS = 5


def reference_metric_ml(geom: np.ndarray) -> np.ndarray:
    """(food area in m^2, at the reference object's scale)^1.5 in mL per photo, from its cues;
    NaN where the photo shows no reference object."""
    geom = np.asarray(geom, dtype=np.float64)
    shows = geom[:, GEOM_CUE_NAMES.index("has_ref")] > 0.5
    log_area = geom[:, GEOM_CUE_NAMES.index("log_food_area_m2")]
    return np.where(shows, np.exp(1.5 * log_area) * ML_PER_CUBIC_METRE, np.nan)


def _views(photos: pd.DataFrame) -> np.ndarray:
    return photos.view.map(cell_text).to_numpy() if "view" in photos else np.full(len(photos), "")


def reference_priors(photos: pd.DataFrame, metric_ml: np.ndarray, seed: int):
    """pairwise_ref's priors fitted on the ``split == "train"`` rows, and V_prior per row.

    A training photo's V_prior is out of fold (fitted without the items of its fold, as a test
    photo's never sees its own volume): in-fold, the prior would already hold the answer and the
    network would learn to trust it more than it deserves. Other rows get the full fit, which is
    the one saved with the model. Returns (None, NaN) without training rows.
    """
    train = (photos.split == "train").to_numpy()
    if not train.any():
        return None, np.full(len(photos), np.nan)
    views, metric = _views(photos), np.asarray(metric_ml, dtype=float)

    def fit(rows: np.ndarray) -> ReferencePriors:
        return ReferencePriors.from_photos(
            photos.category[rows], views[rows], metric[rows], photos.gt_volume_ml[rows], photos.item_id[rows]
        )

    full = fit(train)
    prior = full.lookup(photos.category, views, metric)
    items = np.array(sorted(set(photos.item_id[train].astype(str))))
    fold_of = dict(zip(items, rng_for(seed, "prior-folds").permutation(len(items)) % PRIOR_FOLDS))
    fold = photos.item_id.astype(str).map(fold_of).to_numpy()
    for k in range(PRIOR_FOLDS):
        held = train & (fold == k)
        if held.any() and (train & ~held).any():
            prior[held] = fit(train & ~held).lookup(photos.category, views, metric)[held]
    return full, prior


def prior_volumes(priors, photos: pd.DataFrame, geom: np.ndarray | None) -> np.ndarray:
    """V_prior (mL) of every row of ``photos`` from fitted priors (a model's, at prediction)."""
    if isinstance(priors, ReferencePriors):
        return priors.lookup(photos.category, _views(photos), reference_metric_ml(geom))
    return priors.lookup(photos.category.astype(str))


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
    train_idx, val_idx = _validation_split(study.photos, study.index("train"), cfg)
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


def _validation_split(photos: pd.DataFrame, rows: np.ndarray, cfg: TrainConfig) -> tuple[np.ndarray, np.ndarray]:
    """``rows`` split into (fit, validation) by ``cfg.val_fraction`` (no validation when 0)."""
    if cfg.val_fraction <= 0:
        return rows, np.zeros(0, dtype=np.int64)
    fit_rows, val_rows = split_validation(photos.iloc[rows], cfg.val_fraction, cfg.seed)
    return rows[fit_rows], rows[val_rows]


def cross_validate(
    study: Study,
    method: str,
    train_cfg: Mapping,
    threads: int,
    folds: int,
    view_idx: np.ndarray,
    feature_stats: str = "train",
    seed: int = 0,
    log: Callable[[str], None] = print,
) -> pd.DataFrame:
    """Item-wise ``folds``-fold cross-validation of ``method`` and its settings on the training items.

    Each fold's items are held out: the priors, the validation hold-out and the fit see only
    the other folds, as a test item is never seen by train. The test split is never read,
    so settings can be chosen by this figure. ``seed`` is the workflow's (the study's), which
    draws pairwise_ref's prior folds as :func:`load_study` does; the train seed draws the CV
    folds, stratified by category (:func:`realscale.folds.stratified_folds`). Returns the
    held-out photos' predictions (``fold``, ``V_est_ml``, ``gt_volume_ml``, ...), one row per photo.
    """
    check_feature_stats(feature_stats)
    cfg = train_config(train_cfg, threads)
    cfg.validate()
    photos = study.photos
    is_train = (photos.split == "train").to_numpy()
    fold = training_item_folds(photos, folds, cfg.seed)
    parts = []
    for k in range(folds):
        held = fold == k
        fitted = photos.assign(split=np.where(is_train & ~held, "train", "held_out"))
        priors, prior_ml = fitted_priors(fitted, method, study.data.geom, seed)
        data = replace(study.data, target=scale_target(method, fitted, prior_ml))
        data = training_data(data, method, cfg, prior_ml)
        fit_idx, val_idx = _validation_split(fitted, np.flatnonzero(is_train & ~held), cfg)
        started = time.perf_counter()
        model, _ = train_scale_model(data, fit_idx, method, cfg, log=lambda _: None, val_idx=val_idx, priors=priors)
        idx = np.flatnonzero(held)
        if feature_stats == "test":
            model = adapted_to(model, data, idx)
        v_hat, _ = predict_scale(model, data, idx, view_idx)
        rows = photos.iloc[idx]
        v_est = scaled_volumes(method, v_hat, rows.V_recon, None if prior_ml is None else prior_ml[idx])
        part = rows[["item_id", "frame_id", "category"]].assign(fold=k, V_est_ml=v_est, gt_volume_ml=rows.gt_volume_ml)
        ape = np.abs(part.V_est_ml - part.gt_volume_ml) / part.gt_volume_ml
        log(
            f"{method}: fold {k + 1}/{folds}, {rows.item_id.nunique()} held-out items: MAPE {100 * ape.mean():.1f}% "
            f"per photo ({time.perf_counter() - started:.0f} s)"
        )
        parts.append(part)
    return pd.concat(parts).reset_index(drop=True)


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


def cues_left_out(keep: Sequence[str]) -> list[str]:
    """The names of GEOM_CUE_NAMES not in ``keep``, in cue order."""
    kept = set(keep)
    return [name for name in GEOM_CUE_NAMES if name not in kept]


def with_cues_only(data, keep: Sequence[str]):
    """The study's pairs with every geometric cue outside ``keep`` set to 0 for training.

    Cues after the first len(GEOM_CUE_NAMES) columns (pairwise_two_view's) are kept. A cue
    constant over the training photos is switched off by the model's standardization
    (``ScaleMLP.set_standardization``), so its value at prediction time can never matter: the
    choice lives in the trained model, and prediction needs no setting of its own.
    """
    geom = np.array(data.geom, dtype=np.float32, copy=True)
    # pairwise_two_view's item cues follow the photo's own; train.cues names only the latter.
    if geom.ndim != 2 or geom.shape[1] < len(GEOM_CUE_NAMES):
        raise InputError(f"train.cues: the cue table has shape {geom.shape}, not (photos, >= {len(GEOM_CUE_NAMES)})")
    geom[:, [GEOM_CUE_NAMES.index(name) for name in cues_left_out(keep)]] = 0.0
    return replace(data, geom=geom)


def with_prior_cue(data, prior_ml):
    """The study's pairs with log V_prior (one per photo row, mL) appended to each photo's cues.

    A prior-relative model predicts log(V / V_prior); with the prior itself as a cue, a food
    that is small for its category (a small coin-scaled area for a large prior) is a linear
    read-out rather than a category lookup the network must learn from 75 items.
    """
    column = np.log(np.asarray(prior_ml, dtype=np.float64)).astype(np.float32)[:, None]
    return replace(data, geom=np.hstack([np.asarray(data.geom, np.float32), column]))
