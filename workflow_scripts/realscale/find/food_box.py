"""Find the food's box in a bare photo: the best box of the food segmenter's score map, then
refined by a box regression on pooled feature maps.

1. **Proposal.** The food segmenter's cell scores (:mod:`.segmenter`), upsampled ``UPSAMPLE``
   times, less ``THRESHOLD``: the box with the largest sum is the one that holds the most food
   and the least background (the maximum-sum rectangle, Kadane's scan over row pairs).
2. **Refinement.** Pooled features of the box (its quarters, and strips on each side of each
   edge, of the feature maps projected on their first ``PROJECTION_DIMS`` principal axes, and
   of the score) give each edge's shift, in the box's width or height, by ridge regression
   (the bounding-box regression of R-CNN, Girshick et al. 2014). It is applied ``STEPS``
   times.

3. **Several foods.** Where the score map above ``SEPARATE`` falls apart into several blobs of at
   least ``MIN_FOOD_SHARE`` of the photo, each is a food: its own proposal (the max-sum box
   within the blob's box grown by ``BLOB_GROWTH``, other blobs left out) is refined the same
   way, largest blob first. Two foods side by side otherwise share one box.

4. **Category.** The feature maps' mean over each found box feeds a category probe
   (:mod:`.category`) fitted on the training photos' food boxes, so that each food of a photo
   gets its own category. In item-wise cross-validation on 400 photos of ECUSTFD's trainval
   items it was right in 92.7%, against 90.2% for the same probe on the whole photo's mean.

The food's mask is then GrabCut prompted by the found box: what a box typed in by hand gets.
The settings were chosen on ECUSTFD's trainval photos (the later shots of each item, which no
workflow run reads); there the found box has IoU >= 0.7 with the annotated one in 97% of
photos, against 88% for the proposal alone; on its 47 two-food ("mix") photos both foods
are found in 79%, and 1% of the single-food photos show a second food.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import cv2
import numpy as np

from .segmenter import FoodSegmenter

UPSAMPLE = 4
THRESHOLD = 0.4
PROJECTION_DIMS = 48
STEPS = 2
RIDGE = 100.0
#: Training boxes per photo: the proposal, and the true box jittered (each edge by a normal
#: shift of ``JITTER_SD`` of its side), so that the regression sees boxes off in every way.
JITTERS = 8
JITTER_SD = 0.12
#: An edge moves by at most this share of the box's side per step (a guard against extrapolation).
MAX_SHIFT = 0.5
#: Several foods: blobs of the score map above this, of at least this share of the photo.
SEPARATE = 0.7
MIN_FOOD_SHARE = 0.005
BLOB_GROWTH = 0.25
#: Strips inside and outside each edge, as a share of the box's side.
STRIP = 0.15

Box = tuple[float, float, float, float]  # x0, y0, x1, y1


def max_sum_box(values: np.ndarray) -> tuple[int, int, int, int] | None:
    """(x0, y0, x1, y1), end-exclusive, of the rectangle of ``values`` (rows, cols) with the
    largest sum; None where no value is positive."""
    rows, cols = values.shape
    if not (values > 0).any():
        return None
    sums = np.vstack([np.zeros(cols), np.cumsum(values, axis=0)])
    best, arg = -np.inf, None
    for top in range(rows):
        strips = sums[top + 1 :] - sums[top]  # column sums of rows top..bottom, one row per bottom
        run = np.zeros(len(strips))
        start = np.zeros(len(strips), dtype=int)
        run_best = np.full(len(strips), -np.inf)
        span = np.zeros((len(strips), 2), dtype=int)
        for col in range(cols):
            fresh = run <= 0
            run = np.where(fresh, strips[:, col], run + strips[:, col])
            start = np.where(fresh, col, start)
            better = run > run_best
            run_best = np.where(better, run, run_best)
            span[better] = np.stack([start[better], np.full(better.sum(), col + 1)], axis=1)
        k = int(np.argmax(run_best))
        if run_best[k] > best:
            best, arg = run_best[k], (int(span[k, 0]), top, int(span[k, 1]), top + 1 + k)
    return arg


class _Pooled:
    """Means over boxes of a (rows, cols, d) grid, by its integral image."""

    def __init__(self, grid: np.ndarray):
        self.rows, self.cols = grid.shape[:2]
        self.sums = np.zeros((self.rows + 1, self.cols + 1, grid.shape[2]))
        self.sums[1:, 1:] = grid.cumsum(axis=0).cumsum(axis=1)

    def mean(self, x0: float, y0: float, x1: float, y1: float) -> np.ndarray:
        x0 = int(np.clip(round(x0), 0, self.cols - 1))
        y0 = int(np.clip(round(y0), 0, self.rows - 1))
        x1 = max(int(np.clip(round(x1), 1, self.cols)), x0 + 1)
        y1 = max(int(np.clip(round(y1), 1, self.rows)), y0 + 1)
        s = self.sums
        return (s[y1, x1] - s[y0, x1] - s[y1, x0] + s[y0, x0]) / ((x1 - x0) * (y1 - y0))

    def box_features(self, box: np.ndarray) -> np.ndarray:
        x0, y0, x1, y1 = box
        w, h = x1 - x0, y1 - y0
        parts = [
            self.mean(x0 + j * w / 2, y0 + i * h / 2, x0 + (j + 1) * w / 2, y0 + (i + 1) * h / 2)
            for i in range(2)
            for j in range(2)
        ]
        dw, dh = max(1.0, STRIP * w), max(1.0, STRIP * h)
        parts += [
            self.mean(x0, y0, x0 + dw, y1), self.mean(x0 - dw, y0, x0, y1),
            self.mean(x1 - dw, y0, x1, y1), self.mean(x1, y0, x1 + dw, y1),
            self.mean(x0, y0, x1, y0 + dh), self.mean(x0, y0 - dh, x1, y0),
            self.mean(x0, y1 - dh, x1, y1), self.mean(x0, y1, x1, y1 + dh),
        ]  # fmt: skip
        geometry = np.array([x0 / self.cols, y0 / self.rows, x1 / self.cols, y1 / self.rows, w / self.cols, h / self.rows])
        return np.concatenate(parts + [geometry])


def _grid(features: np.ndarray, segmenter: FoodSegmenter, centre: np.ndarray, axes: np.ndarray) -> tuple[np.ndarray, _Pooled]:
    features = np.asarray(features, dtype=np.float32)
    rows, cols, depth = features.shape
    scores = segmenter.score_map(features)
    flat = (features.reshape(-1, depth) - centre) @ axes
    grid = np.concatenate([flat, scores.reshape(-1, 1)], axis=1).reshape(rows, cols, -1).astype(np.float32)
    grid = cv2.resize(grid, (cols * UPSAMPLE, rows * UPSAMPLE), interpolation=cv2.INTER_LINEAR)
    return grid[..., -1], _Pooled(grid)


def _shifts(box: np.ndarray, truth: np.ndarray) -> np.ndarray:
    w, h = box[2] - box[0], box[3] - box[1]
    return (truth - box) / np.array([w, h, w, h])


def _shifted(box: np.ndarray, shifts: np.ndarray) -> np.ndarray:
    w, h = box[2] - box[0], box[3] - box[1]
    return box + shifts * np.array([w, h, w, h])


@dataclass(frozen=True)
class FoodBoxFinder:
    segmenter: FoodSegmenter
    centre: np.ndarray  # (d,) the feature maps' mean
    axes: np.ndarray  # (d, PROJECTION_DIMS) principal axes, whitened
    x_mean: np.ndarray  # the box features' mean and scale
    x_scale: np.ndarray
    weights: np.ndarray  # (p, 4) ridge weights of the edges' shifts
    bias: np.ndarray  # (4,)
    info: dict

    def grid(self, features: np.ndarray) -> tuple[np.ndarray, _Pooled]:
        """The upsampled score map, and the pooled grid of projected features beside it."""
        return _grid(features, self.segmenter, self.centre, self.axes)

    def refine(self, pooled: _Pooled, box: np.ndarray) -> np.ndarray:
        for _ in range(STEPS):
            shifts = ((pooled.box_features(box) - self.x_mean) / self.x_scale) @ self.weights + self.bias
            box = _shifted(box, np.clip(shifts, -MAX_SHIFT, MAX_SHIFT))
            box = np.clip(box, 0, [pooled.cols, pooled.rows, pooled.cols, pooled.rows])
            if box[2] - box[0] < 1 or box[3] - box[1] < 1:
                return box
        return box

    def to_dict(self) -> dict:
        return {
            "segmenter": self.segmenter.to_dict(),
            "centre": self.centre.tolist(),
            "axes": self.axes.tolist(),
            "x_mean": self.x_mean.tolist(),
            "x_scale": self.x_scale.tolist(),
            "weights": self.weights.tolist(),
            "bias": self.bias.tolist(),
            **self.info,
        }

    @classmethod
    def from_dict(cls, data: dict) -> "FoodBoxFinder":
        arrays = {k: np.asarray(data[k], dtype=np.float64) for k in ("centre", "axes", "x_mean", "x_scale", "weights", "bias")}
        info = {k: v for k, v in data.items() if k not in arrays and k != "segmenter"}
        return cls(FoodSegmenter.from_dict(data["segmenter"]), info=info, **arrays)


def _grid_box(box: Box, photo_shape: tuple[int, int], grid_shape: tuple[int, int]) -> np.ndarray:
    (height, width), (rows, cols) = photo_shape, grid_shape
    return np.array([box[0] * cols / width, box[1] * rows / height, box[2] * cols / width, box[3] * rows / height])


def box_feature(features: np.ndarray, box: Box, photo_shape: tuple[int, int]) -> np.ndarray:
    """The feature maps' mean over the cells that ``box`` (pixels of the photo of ``photo_shape``)
    covers: the food's own features, for its category."""
    rows, cols = features.shape[:2]
    x0, y0, x1, y1 = _grid_box(box, photo_shape, (rows, cols))
    c0, r0 = min(int(np.floor(x0)), cols - 1), min(int(np.floor(y0)), rows - 1)
    c1, r1 = max(int(np.ceil(x1)), c0 + 1), max(int(np.ceil(y1)), r0 + 1)
    return features[max(r0, 0) : r1, max(c0, 0) : c1].astype(np.float64).mean(axis=(0, 1))


def fit_food_box_finder(
    features: Sequence[np.ndarray],
    boxes: Sequence[Box],
    photo_shapes: Sequence[tuple[int, int]],
    segmenter: FoodSegmenter,
    seed: int = 0,
) -> FoodBoxFinder:
    """Fit the refinement on training photos' feature maps and their food boxes (pixels of the
    photo of ``photo_shapes`` (height, width)), for the fitted ``segmenter``."""
    rng = np.random.default_rng(seed)
    cells = np.concatenate(
        [f.reshape(-1, f.shape[2])[rng.choice(f.shape[0] * f.shape[1], min(60, f.shape[0] * f.shape[1]), replace=False)] for f in features]
    ).astype(np.float64)
    centre = cells.mean(axis=0)
    _, singular, basis = np.linalg.svd(cells - centre, full_matrices=False)
    dims = min(PROJECTION_DIMS, len(singular))
    axes = basis[:dims].T / np.maximum(singular[:dims], 1e-9) * np.sqrt(len(cells))
    rows_x, rows_y = [], []
    for feature, box, shape in zip(features, boxes, photo_shapes):
        scores, pooled = _grid(feature, segmenter, centre, axes)
        truth = _grid_box(box, shape, scores.shape)
        w, h = truth[2] - truth[0], truth[3] - truth[1]
        starts = [truth + rng.normal(0.0, JITTER_SD, 4) * np.array([w, h, w, h]) for _ in range(JITTERS)]
        proposal = max_sum_box(scores - THRESHOLD)
        if proposal is not None:
            starts.append(np.array(proposal, dtype=float))
        for start in starts:
            if start[2] - start[0] >= 2 and start[3] - start[1] >= 2:
                rows_x.append(pooled.box_features(start))
                rows_y.append(_shifts(start, truth))
    if not rows_x:
        raise ValueError("no training photo has a food box: cannot fit the food box finder")
    x, y = np.asarray(rows_x), np.asarray(rows_y)
    x_mean, x_scale = x.mean(axis=0), x.std(axis=0) + 1e-6
    z = (x - x_mean) / x_scale
    bias = y.mean(axis=0)
    weights = np.linalg.solve(z.T @ z + RIDGE * np.eye(z.shape[1]), z.T @ (y - bias))
    info = {"photos": len(features), "boxes": int(len(y))}
    return FoodBoxFinder(segmenter, centre, axes, x_mean, x_scale, weights, bias, info)


@dataclass(frozen=True)
class FoundBox:
    box: Box  # pixels of the photo
    score: float  # the mean food score inside it


def _found(finder: FoodBoxFinder, pooled: _Pooled, proposal, photo_shape, grid_shape) -> FoundBox:
    box = finder.refine(pooled, np.array(proposal, dtype=float))
    if box[2] - box[0] < 1 or box[3] - box[1] < 1:
        box = np.array(proposal, dtype=float)
    (height, width), (rows, cols) = photo_shape, grid_shape
    pixels = (box[0] * width / cols, box[1] * height / rows, box[2] * width / cols, box[3] * height / rows)
    return FoundBox(tuple(round(float(v), 1) for v in pixels), float(pooled.mean(*box)[-1]))


def find_food_boxes(features: np.ndarray, finder: FoodBoxFinder, photo_shape: tuple[int, int]) -> list[FoundBox]:
    """Each food's box in the photo of ``photo_shape`` (height, width) whose feature maps are
    ``features``, the largest first; empty where no cell scores as food."""
    scores, pooled = finder.grid(features)
    rows, cols = scores.shape
    count, blobs, stats, _ = cv2.connectedComponentsWithStats((scores > SEPARATE).astype(np.uint8), connectivity=4)
    foods = [k for k in range(1, count) if stats[k, cv2.CC_STAT_AREA] >= MIN_FOOD_SHARE * rows * cols]
    if len(foods) < 2:
        proposal = max_sum_box(scores - THRESHOLD)
        return [] if proposal is None else [_found(finder, pooled, proposal, photo_shape, scores.shape)]
    found = []
    for k in sorted(foods, key=lambda k: -stats[k, cv2.CC_STAT_AREA]):
        x, y, w, h = stats[k, :4]
        x0, y0 = max(0, int(x - BLOB_GROWTH * w)), max(0, int(y - BLOB_GROWTH * h))
        x1, y1 = min(cols, int(x + w + BLOB_GROWTH * w)), min(rows, int(y + h + BLOB_GROWTH * h))
        region = np.full_like(scores, -1.0)
        region[y0:y1, x0:x1] = scores[y0:y1, x0:x1]
        region[(blobs != k) & (blobs != 0)] = 0.0  # another food is not this one
        proposal = max_sum_box(region - THRESHOLD)
        if proposal is not None:
            found.append(_found(finder, pooled, proposal, photo_shape, scores.shape))
    return found


def find_food_box(features: np.ndarray, finder: FoodBoxFinder, photo_shape: tuple[int, int]) -> FoundBox | None:
    """The (largest) food's box; None where no cell scores as food."""
    found = find_food_boxes(features, finder, photo_shape)
    return found[0] if found else None
