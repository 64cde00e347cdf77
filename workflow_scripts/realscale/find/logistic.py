"""L2-regularised multinomial logistic regression on standardised features (scipy's L-BFGS).

Deterministic on the CPU, a few hundred features at most, and a JSON-serialisable fit: what the
finders of a bare photo need, without a learning library.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Sequence

import numpy as np
from scipy.optimize import minimize
from scipy.special import log_softmax, softmax


@dataclass(frozen=True)
class Logistic:
    """A fitted model: ``softmax(((x - mean) / scale) @ weights + bias)`` over ``classes``."""

    classes: tuple[str, ...]
    mean: np.ndarray  # (d,)
    scale: np.ndarray  # (d,)
    weights: np.ndarray  # (d, k)
    bias: np.ndarray  # (k,)

    def probabilities(self, features: np.ndarray) -> np.ndarray:
        """(n, k) class probabilities of (n, d) features."""
        z = (np.asarray(features, dtype=np.float64) - self.mean) / self.scale
        return softmax(z @ self.weights + self.bias, axis=1)

    def to_dict(self) -> dict:
        return {
            "classes": list(self.classes),
            "mean": self.mean.tolist(),
            "scale": self.scale.tolist(),
            "weights": self.weights.tolist(),
            "bias": self.bias.tolist(),
        }

    @classmethod
    def from_dict(cls, data: dict) -> "Logistic":
        return cls(
            classes=tuple(data["classes"]),
            mean=np.asarray(data["mean"], dtype=np.float64),
            scale=np.asarray(data["scale"], dtype=np.float64),
            weights=np.asarray(data["weights"], dtype=np.float64).reshape(len(data["mean"]), len(data["classes"])),
            bias=np.asarray(data["bias"], dtype=np.float64),
        )


def fit_logistic(
    features: np.ndarray,
    labels: np.ndarray,
    classes: tuple[str, ...],
    l2: float = 1.0,
    sample_weight: np.ndarray | None = None,
    max_iter: int = 500,
) -> Logistic:
    """Fit on (n, d) ``features`` and (n,) integer ``labels`` into ``classes``.

    ``l2`` is the penalty on the weights (not the bias) per unit of total sample weight; the
    loss is the weighted mean cross-entropy, so the penalty means the same at any n.
    """
    x = np.asarray(features, dtype=np.float64)
    y = np.asarray(labels, dtype=np.int64)
    n, d = x.shape
    k = len(classes)
    if n == 0 or k < 2:
        raise ValueError(f"a logistic fit needs rows of at least two classes (got {n} rows, {k} classes)")
    w_rows = np.ones(n) if sample_weight is None else np.asarray(sample_weight, dtype=np.float64)
    w_rows = w_rows / w_rows.sum()
    mean = x.mean(axis=0)
    scale = x.std(axis=0)
    scale[scale < 1e-9] = 1.0
    z = (x - mean) / scale
    onehot = np.zeros((n, k))
    onehot[np.arange(n), y] = 1.0

    def loss_and_grad(theta: np.ndarray) -> tuple[float, np.ndarray]:
        weights, bias = theta[: d * k].reshape(d, k), theta[d * k :]
        logits = z @ weights + bias
        log_p = log_softmax(logits, axis=1)
        loss = -(w_rows * (onehot * log_p).sum(axis=1)).sum() + 0.5 * l2 * (weights**2).sum()
        residual = (np.exp(log_p) - onehot) * w_rows[:, None]
        grad_w = z.T @ residual + l2 * weights
        return float(loss), np.concatenate([grad_w.ravel(), residual.sum(axis=0)])

    result = minimize(loss_and_grad, np.zeros(d * k + k), jac=True, method="L-BFGS-B", options={"maxiter": max_iter})
    theta = result.x
    return Logistic(tuple(classes), mean, scale, theta[: d * k].reshape(d, k), theta[d * k :])


def photo_balanced_weights(labels_per_photo: Sequence[np.ndarray]) -> np.ndarray:
    """Row weights for a fit over photos' candidates: each photo's rows weigh as much in total as
    another's, and the positive rows (label 1) as much as the rest."""
    weights = np.concatenate([np.full(len(labels), 1.0 / len(labels)) for labels in labels_per_photo])
    positive = np.concatenate(labels_per_photo) == 1
    weights[positive] *= weights[~positive].sum() / weights[positive].sum()
    return weights
