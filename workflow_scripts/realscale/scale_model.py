"""The Real-Scale Module: an MLP from frozen features to the volume scale factor.

The network maps a photo feature f(x), a render feature f(r_i), or both, to the
volume scale factor v = V_gt / V_recon (mL per canonical-unit^3); for the
``image_direct`` baseline it maps f(x) straight to V_gt in mL, and for the
``pairwise_prior`` extension to v = V_gt / V_prior, the volume relative to its
category's training prior (:class:`CategoryPriors`, stored with the model), and for the
``pairwise_ref`` extension relative to the photo's reference-object prior
(:class:`ReferencePriors`: the coin-scaled food area, corrected per category and view). One model class
and one training loop (``realscale.train``) serve every method; the method's row of
``methods.TABLE`` selects which feature blocks form the input.

Output bound: the network predicts log v through a scaled sigmoid,
``log v_hat = lo + (hi - lo) * sigmoid(z)``, where [lo, hi] is the training range
of log v widened by ``margin`` on each side. A prediction therefore always lies
in [exp(lo), exp(hi)] and cannot explode the way an unbounded exp() did in a
trial (205,757% MAPE).
"""

from __future__ import annotations

import copy
import math
import os
from dataclasses import dataclass, field, replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd
import torch
from torch import nn

from .errors import ConfigError, InputError
from .io import atomic_path
from .methods import BY_NAME, LEARNED_METHODS
from .priors import CategoryPriors, ReferencePriors, priors_from_dict

#: Methods served by the model; each name selects the input blocks (methods.TABLE).
METHODS: tuple[str, ...] = LEARNED_METHODS
#: Checkpoint layout version; bump when the saved dict changes.
CHECKPOINT_FORMAT = 1
#: A feature whose train-set std is below this is constant; it is centred but not scaled.
MIN_FEATURE_STD = 1e-6
#: Pairs per forward pass at prediction time (bounds memory, not results).
PREDICT_CHUNK_PAIRS = 16384


@dataclass
class PairData:
    """Feature tables for the Real-Scale Module (built by the workflow glue).

    photo_feats:  float32 (P, d)    f(x), one row per input photo (item/frame)
    render_feats: float32 (R, m, d) f(r_i) of the m views of each reconstructed mesh;
                                    may be None for photo-only methods (no mesh)
    photo_render: int (P,)          render row (mesh) each photo pairs with (None with no renders)
    target:       float32 (P,)      v = V_gt / V_recon, V_gt in mL for ``image_direct``, or
                                    V_gt / V_prior for ``pairwise_prior``;
                                    may be NaN for photos never used for training/validation
    geom:         float32 (P, g) or None  explicit geometric cues per photo (GEOM_METHODS)
    """

    photo_feats: np.ndarray
    render_feats: np.ndarray | None
    photo_render: np.ndarray | None
    target: np.ndarray
    geom: np.ndarray | None = None

    n_photos = property(lambda self: int(self.photo_feats.shape[0]), doc="Photos, P.")
    feat_dim = property(lambda self: int(self.photo_feats.shape[1]), doc="Feature dimension, d.")

    @property
    def n_views(self) -> int:
        """Views per mesh, m (1 when there are no renders)."""
        return 1 if self.render_feats is None else int(self.render_feats.shape[1])

    @property
    def geom_dim(self) -> int:
        """Geometric cues per photo, g (0 without them)."""
        return 0 if self.geom is None else int(self.geom.shape[1])

    def validate(self, method: str, photo_idx: np.ndarray | None = None) -> None:
        """Check shapes, and finiteness of the rows ``photo_idx`` (all rows if None) uses."""
        check_method(method)
        photo = np.asarray(self.photo_feats)
        if photo.ndim != 2:
            raise InputError(f"photo_feats must be (P, d), got shape {photo.shape}")
        n = photo.shape[0]
        if np.asarray(self.target).shape != (n,):
            raise InputError(f"target must be ({n},), got shape {np.asarray(self.target).shape}")
        rows = np.arange(n) if photo_idx is None else np.asarray(photo_idx)
        if uses_photo(method):
            _check_finite("photo_feats", photo[rows], rows)
        if uses_render(method):
            if self.render_feats is None or self.photo_render is None:
                raise InputError(f"method {method!r} needs render features but render_feats is None")
            render = np.asarray(self.render_feats)
            if render.ndim != 3 or render.shape[2] != photo.shape[1] or render.shape[1] < 1:
                raise InputError(
                    f"render_feats must be (R, m, {photo.shape[1]}) with m >= 1, got shape {render.shape}"
                )
            pairing = np.asarray(self.photo_render)
            if pairing.shape != (n,) or not np.issubdtype(pairing.dtype, np.integer):
                raise InputError(f"photo_render must be int ({n},), got {pairing.dtype} {pairing.shape}")
            if n and (pairing.min() < 0 or pairing.max() >= render.shape[0]):
                raise InputError(f"photo_render points outside the {render.shape[0]} render rows")
            render_rows = np.unique(pairing[rows])
            for start in range(0, len(render_rows), 256):  # chunked: render tables can be GBs
                chunk = render_rows[start : start + 256]
                _check_finite("render_feats", render[chunk].reshape(len(chunk), -1), chunk)
        if uses_geom(method):
            if self.geom is None:
                raise InputError(f"method {method!r} needs geometric cues but geom is None")
            geom = np.asarray(self.geom)
            if geom.ndim != 2 or geom.shape[0] != n or geom.shape[1] < 1:
                raise InputError(f"geom must be ({n}, g) with g >= 1, got shape {geom.shape}")
            _check_finite("geom", geom[rows], rows)


def _check_finite(name: str, values: np.ndarray, rows: np.ndarray) -> None:
    bad = ~np.isfinite(values).reshape(len(values), -1).all(axis=1)
    if bad.any():
        first = [int(r) for r in np.asarray(rows)[bad][:5]]
        raise InputError(f"{name} holds NaN or Inf in row(s) {first} ({int(bad.sum())} rows in all)")


def check_method(method: str) -> None:
    if method not in METHODS:
        raise ConfigError(f"method: unknown {method!r}; choose one of {', '.join(METHODS)}")


def uses_photo(method: str) -> bool:
    return "photo" in BY_NAME[method].blocks


def uses_render(method: str) -> bool:
    return "render" in BY_NAME[method].blocks


def uses_geom(method: str) -> bool:
    return "geom" in BY_NAME[method].blocks


def uses_prior(method: str) -> bool:
    return BY_NAME[method].target == "prior_scale"


def predicts_volume(method: str) -> bool:
    """image_direct: the model's output is V itself, in mL, not a scale factor."""
    return BY_NAME[method].target == "volume"


def scaled_volumes(method: str, v_hat: np.ndarray, v_recon: np.ndarray, v_prior: np.ndarray | None) -> np.ndarray:
    """V_est in mL from the model's scale: v_hat itself for image_direct, v_hat x V_prior for the
    prior-relative methods, v_hat x V_recon (the photo's reconstruction) otherwise."""
    v_hat = np.asarray(v_hat, dtype=float)
    if predicts_volume(method):
        return v_hat
    return v_hat * np.asarray(v_prior if uses_prior(method) else v_recon, dtype=float)


def scale_target(method: str, photos: pd.DataFrame, prior_ml: np.ndarray | None) -> np.ndarray:
    """What the model learns per photo, the inverse of :func:`scaled_volumes`: V_gt in mL
    (image_direct), V_gt / V_prior (the prior-relative methods) or V_gt / V_recon."""
    if predicts_volume(method):
        target = photos.gt_volume_ml.to_numpy(dtype=float)
    elif uses_prior(method):
        target = photos.gt_volume_ml.to_numpy(dtype=float) / prior_ml
    else:
        target = photos.gt_volume_ml.to_numpy(dtype=float) / photos.V_recon.to_numpy(dtype=float)
    return target.astype(np.float32)


#: How prediction standardizes the image features: the training photos' statistics, or the test photos' own.
FEATURE_STATS: tuple[str, ...] = ("train", "test")


def check_feature_stats(value: str) -> None:
    if value not in FEATURE_STATS:
        raise InputError(f"predict.feature_stats must be one of {', '.join(FEATURE_STATS)}, got {value!r}")


def input_dim(method: str, feat_dim: int) -> int:
    """Width of the feature block (photo and/or render features) for ``method``."""
    return feat_dim * (int(uses_photo(method)) + int(uses_render(method)))


def _put_standardization(mean_buf: torch.Tensor, scale_buf: torch.Tensor, mean, std, constant_scale: float) -> None:
    std = np.asarray(std, dtype=np.float64)
    scale = np.where(std > MIN_FEATURE_STD, 1.0 / np.maximum(std, MIN_FEATURE_STD), constant_scale)
    mean_buf.copy_(torch.as_tensor(np.asarray(mean), dtype=torch.float32))
    scale_buf.copy_(torch.as_tensor(scale, dtype=torch.float32))


class ScaleMLP(nn.Module):
    """3-layer MLP: standardized features -> hidden1 -> hidden2 -> 1, bounded in log space.

    With geometric cues (``geom_dim > 0``) the cues are standardized and passed
    through a small branch of their own (g -> geom_width, ReLU). The branch and
    the feature block enter the first hidden layer through separate linear maps,
    each initialised for its own fan-in, so a handful of cues starts with the same
    share of the hidden pre-activation as thousands of features, by design rather
    than by repeating them; the branch also adds linearly to the output logit, a
    direct path for a scale that the cues alone explain.
    ``forward`` returns log v_hat in [lo, hi].
    """

    def __init__(
        self,
        in_dim: int,
        hidden: tuple[int, int],
        log_lo: float,
        log_hi: float,
        dropout: float = 0.0,
        geom_dim: int = 0,
        geom_width: int = 32,
    ):
        super().__init__()
        if not log_hi > log_lo:
            raise ConfigError(f"log bounds must satisfy hi > lo, got [{log_lo}, {log_hi}]")
        hidden1, hidden2 = (int(h) for h in hidden)
        self.in_dim, self.geom_dim = int(in_dim), int(geom_dim)
        self.register_buffer("feat_mean", torch.zeros(in_dim))
        self.register_buffer("feat_scale", torch.ones(in_dim))  # 1 / std
        self.register_buffer("geom_mean", torch.zeros(geom_dim))
        self.register_buffer("geom_scale", torch.ones(geom_dim))
        self.register_buffer("log_bounds", torch.tensor([log_lo, log_hi], dtype=torch.float32))
        self._refresh_bounds()
        self.register_load_state_dict_post_hook(lambda module, _keys: module._refresh_bounds())
        self.feat_in = nn.Linear(in_dim, hidden1)
        if geom_dim:
            self.geom_branch = nn.Sequential(nn.Linear(geom_dim, geom_width), nn.ReLU())
            self.geom_in = nn.Linear(geom_width, hidden1, bias=False)
            self.geom_out = nn.Linear(geom_width, 1, bias=False)
        self.hidden = nn.Linear(hidden1, hidden2)
        self.out = nn.Linear(hidden2, 1)
        self.dropout = float(dropout)

    def set_standardization(
        self, feat_mean: np.ndarray, feat_std: np.ndarray, geom_mean=None, geom_std=None
    ) -> None:
        """Store train-set mean/std; features with std below MIN_FEATURE_STD are only centred.

        A geometric cue that never varied over the training photos is switched off (scale 0):
        its weights never learned anything, so a test photo where it does vary (a coin or a
        known plate that the training photos lacked) must not feed them.
        """

        _put_standardization(self.feat_mean, self.feat_scale, feat_mean, feat_std, 1.0)
        if self.geom_dim:
            _put_standardization(self.geom_mean, self.geom_scale, geom_mean, geom_std, 0.0)

    def adapt_features(self, feat_mean: np.ndarray, feat_std: np.ndarray) -> None:
        """Standardize the image features with other statistics (the cues keep their training ones)."""
        _put_standardization(self.feat_mean, self.feat_scale, feat_mean, feat_std, 1.0)

    def _refresh_bounds(self) -> None:
        # Python floats for the per-step arithmetic; the buffer stays the saved truth.
        self._log_lo = float(self.log_bounds[0])
        self._log_span = float(self.log_bounds[1] - self.log_bounds[0])

    def _drop(self, h: torch.Tensor) -> torch.Tensor:
        # Skipped entirely at p = 0: a no-op dropout still costs a kernel per step.
        return nn.functional.dropout(h, self.dropout, self.training) if self.dropout else h

    def forward(self, feats: torch.Tensor, geom: torch.Tensor | None = None) -> torch.Tensor:
        pre = self.feat_in((feats - self.feat_mean) * self.feat_scale)
        if self.geom_dim:
            if geom is None:
                raise ValueError("this model was trained with geometric cues; pass geom")
            cues = self.geom_branch((geom - self.geom_mean) * self.geom_scale)
            pre = pre + self.geom_in(cues)
        h = self._drop(torch.relu(pre))
        h = self._drop(torch.relu(self.hidden(h)))
        z = self.out(h)
        if self.geom_dim:
            z = z + self.geom_out(cues)
        z = z.squeeze(-1)
        return torch.sigmoid(z).mul(self._log_span).add(self._log_lo)


class ScaleEnsemble(nn.Module):
    """Members trained alike from different seeds; ``forward`` is the mean of their log v_hat.

    The mean in log space is the geometric mean of the members' scales. It averages out what a
    single model's seed decides (its initialisation, batch order and feature noise), which
    across datasets moves a method's MAPE by several points (docs/experiments.md, "An ensemble of 5 seeds").
    Every member shares the training set, its standardization and its log bounds.
    """

    def __init__(self, members: list[ScaleMLP]):
        super().__init__()
        if len(members) < 2:
            raise ConfigError(f"an ensemble needs at least 2 members, got {len(members)}")
        self.members = nn.ModuleList(members)

    @property
    def log_bounds(self) -> torch.Tensor:
        return self.members[0].log_bounds

    def adapt_features(self, feat_mean: np.ndarray, feat_std: np.ndarray) -> None:
        for member in self.members:
            member.adapt_features(feat_mean, feat_std)

    def forward(self, feats: torch.Tensor, geom: torch.Tensor | None = None) -> torch.Tensor:
        return torch.stack([member(feats, geom) for member in self.members]).mean(dim=0)


def members_of(net: ScaleMLP | ScaleEnsemble) -> list[ScaleMLP]:
    """The networks a model averages: its ensemble's members, or the one network."""
    return list(net.members) if isinstance(net, ScaleEnsemble) else [net]


@dataclass
class ScaleModel:
    """A trained Real-Scale Module: the network (or an ensemble of them) plus what is needed to use it."""

    net: ScaleMLP | ScaleEnsemble
    method: str
    feat_dim: int
    geom_dim: int
    config: dict[str, Any] = field(default_factory=dict)
    info: dict[str, Any] = field(default_factory=dict)  # training-set sizes, final loss ...
    priors: CategoryPriors | ReferencePriors | None = None  # the training priors (PRIOR_METHODS only)

    @property
    def bounds(self) -> tuple[float, float]:
        """Prediction range [exp(lo), exp(hi)] of v_hat."""
        lo, hi = (float(b) for b in self.net.log_bounds)
        return math.exp(lo), math.exp(hi)


def normalized_l1(pred: torch.Tensor, target: torch.Tensor) -> torch.Tensor:
    """The paper's loss: mean over pairs of |v - v_hat| / v (dimensionless)."""
    return ((target - pred).abs() / target).mean()


def log_bounds_from_targets(targets: np.ndarray, margin: float) -> tuple[float, float]:
    """[lo, hi]: the range of log(targets) widened by ``margin`` (natural-log units) each side."""
    if not margin > 0:
        raise ConfigError(f"margin: must be > 0 (natural-log units), got {margin}")
    logs = np.log(np.asarray(targets, dtype=np.float64))
    return float(logs.min() - margin), float(logs.max() + margin)


def check_targets(targets: np.ndarray, photo_idx: np.ndarray) -> None:
    bad = ~(np.isfinite(targets) & (targets > 0))
    if bad.any():
        rows = [int(r) for r in np.asarray(photo_idx)[bad][:5]]
        raise InputError(f"target must be finite and > 0; bad photo row(s) {rows}")


class FeatureTables:
    """PairData moved to tensors once; ``gather`` builds a batch of model inputs by index."""

    def __init__(self, data: PairData, method: str, device: torch.device):
        self.method = method
        self.n_views = data.n_views
        self.photo = torch.as_tensor(np.asarray(data.photo_feats, dtype=np.float32), device=device)
        self.render = self.photo_render = None
        if uses_render(method):
            render = np.asarray(data.render_feats, dtype=np.float32)
            # Flattened to (R * m, d) so a batch is one index_select, not a 2-D gather.
            self.render = torch.as_tensor(render.reshape(-1, render.shape[2]), device=device)
            self.photo_render = torch.as_tensor(np.asarray(data.photo_render, dtype=np.int64), device=device)
        self.geom = (
            torch.as_tensor(np.asarray(data.geom, dtype=np.float32), device=device)
            if uses_geom(method)
            else None
        )

    def render_rows(self, photo: torch.Tensor, view: torch.Tensor) -> torch.Tensor:
        """Row of the flattened render table for each pair (photo[k], view[k]) (view if unused)."""
        if self.photo_render is None:
            return view
        return self.photo_render.index_select(0, photo) * self.n_views + view

    def gather(
        self, photo: torch.Tensor, render_row: torch.Tensor
    ) -> tuple[torch.Tensor, torch.Tensor | None]:
        """Inputs for pairs (photo[k], render_row[k]): (features (n, in_dim), geom (n, g) or None)."""
        blocks = []
        if uses_photo(self.method):
            blocks.append(self.photo.index_select(0, photo))
        if uses_render(self.method):
            blocks.append(self.render.index_select(0, render_row))
        feats = blocks[0] if len(blocks) == 1 else torch.cat(blocks, dim=1)
        geom = None if self.geom is None else self.geom.index_select(0, photo)
        return feats, geom


def feature_standardization(
    data: PairData, method: str, photo_idx: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray | None, np.ndarray | None]:
    """Mean/std of the model input over every (photo, view) pair of ``photo_idx``.

    Computed in float64 from per-row sums, so the pair table is never materialised.
    Returns (feat_mean, feat_std, geom_mean, geom_std); the geom pair is None unless
    the method uses cues.
    """
    means, stds = [], []
    if uses_photo(method):
        photo = np.asarray(data.photo_feats)[photo_idx].astype(np.float64)
        means.append(photo.mean(axis=0))
        stds.append(photo.std(axis=0))
    if uses_render(method):
        counts = np.bincount(np.asarray(data.photo_render)[photo_idx], minlength=data.render_feats.shape[0])
        rows = np.flatnonzero(counts)
        total = np.zeros(data.feat_dim)
        total_sq = np.zeros(data.feat_dim)
        for start in range(0, len(rows), 256):  # chunked float64 accumulation
            chunk = rows[start : start + 256]
            views = np.asarray(data.render_feats)[chunk].astype(np.float64)
            weight = counts[chunk][:, None]
            total += (weight * views.sum(axis=1)).sum(axis=0)
            total_sq += (weight * (views**2).sum(axis=1)).sum(axis=0)
        n_pairs = len(photo_idx) * data.n_views
        mean = total / n_pairs
        means.append(mean)
        stds.append(np.sqrt(np.maximum(total_sq / n_pairs - mean**2, 0.0)))
    geom_mean = geom_std = None
    if uses_geom(method):
        geom = np.asarray(data.geom)[photo_idx].astype(np.float64)
        geom_mean, geom_std = geom.mean(axis=0), geom.std(axis=0)
    return np.concatenate(means), np.concatenate(stds), geom_mean, geom_std


def adapted_to(model: ScaleModel, data: PairData, photo_idx: np.ndarray) -> ScaleModel:
    """``model`` with its image features standardized by the statistics of ``photo_idx``'s own pairs.

    Unsupervised adaptation to a test set from another domain (``predict.feature_stats: test``),
    in the spirit of AdaBN (Li et al. 2016, "Revisiting Batch Normalization For Practical Domain
    Adaptation"): frozen ImageNet features of real photos sit away from those of the synthetic
    training photos, and re-centring them moves the network's input back to where it learned.
    Uses no labels; the geometric cues, which are physical sizes, keep their training statistics.
    """
    feat_mean, feat_std, _, _ = feature_standardization(data, model.method, photo_idx)
    net = copy.deepcopy(model.net)
    net.adapt_features(feat_mean, feat_std)
    return replace(model, net=net, info={**model.info, "feature_stats": f"adapted to {len(photo_idx)} photos"})


def even_view_subsample(n_views: int, n_pick: int) -> np.ndarray:
    """``n_pick`` render indices spread evenly over 0 .. n_views-1 (in render order)."""
    if not 1 <= n_pick <= n_views:
        raise ConfigError(f"views: need 1 <= n_pick <= {n_views}, got {n_pick}")
    return np.unique(np.floor(np.arange(n_pick) * (n_views / n_pick)).astype(np.int64))


def _resolve_view_idx(view_idx, n_views: int) -> np.ndarray:
    if view_idx is None:
        return np.arange(n_views)
    views = np.asarray(view_idx, dtype=np.int64).reshape(-1)
    if views.size == 0 or views.min() < 0 or views.max() >= n_views:
        raise ConfigError(f"view_idx must be non-empty indices in [0, {n_views}), got {views.tolist()}")
    return views


@torch.no_grad()
def predict_log_pairs(
    model: ScaleModel, tables: FeatureTables, photo: np.ndarray, view: np.ndarray
) -> np.ndarray:
    """log v_hat for each pair (photo[k], view[k]), in chunks of PREDICT_CHUNK_PAIRS."""
    device = tables.photo.device
    was_training = model.net.training
    model.net.eval()
    out = []
    try:
        for start in range(0, len(photo), PREDICT_CHUNK_PAIRS):
            p = torch.as_tensor(photo[start : start + PREDICT_CHUNK_PAIRS], device=device)
            v = torch.as_tensor(view[start : start + PREDICT_CHUNK_PAIRS], device=device)
            feats, geom = tables.gather(p, tables.render_rows(p, v))
            out.append(model.net(feats, geom).double().cpu().numpy())
    finally:
        model.net.train(was_training)
    return np.concatenate(out) if out else np.zeros(0)


def predict_with_tables(
    model: ScaleModel, tables: FeatureTables, photo_idx: np.ndarray, view_idx=None
) -> tuple[np.ndarray, np.ndarray]:
    """As :func:`predict_scale`, on tables already moved to the model's device."""
    photo_idx = np.asarray(photo_idx, dtype=np.int64).reshape(-1)
    if uses_render(model.method):
        views = _resolve_view_idx(view_idx, tables.n_views)
    else:
        views = np.zeros(1, dtype=np.int64)  # the render block is unused: one prediction per photo
    photo = np.repeat(photo_idx, len(views))
    view = np.tile(views, len(photo_idx))
    per_view = np.exp(predict_log_pairs(model, tables, photo, view)).reshape(len(photo_idx), len(views))
    return per_view.mean(axis=1), per_view.std(axis=1)


def predict_scale(
    model: ScaleModel, data: PairData, photo_idx, view_idx=None
) -> tuple[np.ndarray, np.ndarray]:
    """Predicted scale per photo: (mean over the selected views of v_hat_i, their std).

    v_hat is in the target's units (mL per canonical-unit^3; mL for ``image_direct``).
    ``view_idx`` selects which of the m rendered views to average (all if None);
    photo-only methods give one prediction per photo, with std 0.
    """
    photo_idx = np.asarray(photo_idx, dtype=np.int64).reshape(-1)
    check_compatible(model, data)
    if photo_idx.size and (photo_idx.min() < 0 or photo_idx.max() >= data.n_photos):
        raise InputError(f"photo_idx points outside the {data.n_photos} photos")
    data.validate(model.method, photo_idx)
    device = next(model.net.parameters()).device
    tables = FeatureTables(data, model.method, device)
    return predict_with_tables(model, tables, photo_idx, view_idx)


def check_compatible(model: ScaleModel, data: PairData) -> None:
    if data.feat_dim != model.feat_dim:
        raise InputError(
            f"features are {data.feat_dim}-d but the model was trained on {model.feat_dim}-d features "
            "(a different encoder?)"
        )
    if uses_geom(model.method) and data.geom_dim != model.geom_dim:
        raise InputError(f"geom has {data.geom_dim} cues but the model was trained on {model.geom_dim}")


def save_model(model: ScaleModel, path: str | os.PathLike) -> None:
    """Write the state dict and metadata (method, dims, bounds, standardization, config, priors) atomically."""
    net = model.net
    first = members_of(net)[0]
    checkpoint = {
        "format": CHECKPOINT_FORMAT,
        "method": model.method,
        "feat_dim": model.feat_dim,
        "geom_dim": model.geom_dim,
        "in_dim": first.in_dim,
        "hidden": [first.feat_in.out_features, first.hidden.out_features],
        "dropout": first.dropout,
        "geom_width": first.geom_in.in_features if first.geom_dim else 0,
        "log_bounds": [float(b) for b in first.log_bounds],
        "config": dict(model.config),
        "info": dict(model.info),
        "priors": None if model.priors is None else model.priors.to_dict(),
        "state_dict": {k: v.detach().cpu() for k, v in net.state_dict().items()},
    }
    if isinstance(net, ScaleEnsemble):  # absent for one network: its checkpoint is a single model's
        checkpoint["members"] = len(net.members)
    with atomic_path(path) as tmp:
        torch.save(checkpoint, tmp)


def load_model(path: str | os.PathLike, device: str = "cpu") -> ScaleModel:
    """Read a checkpoint written by :func:`save_model` (tensors and plain values only)."""
    path = Path(path)
    if not path.is_file():
        raise InputError(f"missing model file {path}", path=path)
    try:
        ckpt = torch.load(path, map_location="cpu", weights_only=True)
        if ckpt.get("format") != CHECKPOINT_FORMAT:
            raise ValueError(f"checkpoint format {ckpt.get('format')!r}, expected {CHECKPOINT_FORMAT}")
        lo, hi = ckpt["log_bounds"]
        members = [
            ScaleMLP(
                ckpt["in_dim"],
                tuple(ckpt["hidden"]),
                lo,
                hi,
                dropout=ckpt["dropout"],
                geom_dim=ckpt["geom_dim"] if uses_geom(ckpt["method"]) else 0,
                geom_width=ckpt["geom_width"] or 1,
            )
            for _ in range(int(ckpt.get("members", 1)))
        ]
        net = ScaleEnsemble(members) if len(members) > 1 else members[0]
        net.load_state_dict(ckpt["state_dict"])
        priors = ckpt.get("priors")  # absent in checkpoints from before PRIOR_METHODS
        priors = None if priors is None else priors_from_dict(priors)
        if uses_prior(ckpt["method"]) and priors is None:
            raise ValueError(f"method {ckpt['method']!r} checkpoint holds no category priors")
    except InputError:
        raise
    except Exception as exc:
        raise InputError(f"cannot load model {path}: {exc}", path=path) from exc
    net.eval()
    net.to(device)
    return ScaleModel(
        net=net,
        method=ckpt["method"],
        feat_dim=ckpt["feat_dim"],
        geom_dim=ckpt["geom_dim"],
        config=ckpt["config"],
        info=ckpt["info"],
        priors=priors,
    )
