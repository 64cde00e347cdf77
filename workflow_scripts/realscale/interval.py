"""An estimate's volume interval, calibrated on held-out photos (split conformal, in log space).

The interval of an estimate V is ``[V / e^q, V * e^q]``, where ``q`` is the conformal quantile
of ``|log(V_est / V_true)|`` over the cross-validated (held-out) predictions of the training
photos: the ``ceil((n + 1) * level)``-th smallest of the n residuals, so that a new photo from
the same distribution falls inside with probability at least ``level`` (Vovk et al. 2005;
Angelopoulos & Bates 2021, section 1). Photos whose scale a reference object set (a blend's
``blended`` rows) err less than the others, so each gets its own ``q`` where both have at least
``MIN_PHOTOS``. A photo that gets its category's typical portion takes the ``typical_portion``
baseline's held-out residuals instead.

The guarantee holds for photos like the training photos: on another domain (synthfood's model
on real photos) the coverage is measured, not promised.
"""

from __future__ import annotations

import math
from statistics import NormalDist
from typing import Mapping

import numpy as np
import pandas as pd

from .methods import TWO_PHOTO_BASELINES, TWO_PHOTO_METHODS
from .plate_share import PART as PLATE_PART

#: The share of held-out photos that the interval is calibrated to hold.
LEVEL = 0.8
#: A stratum (photos with or without a reference object) needs this many photos of its own.
MIN_PHOTOS = 20
#: The mean error that a confident answer's interval may imply: 15%.
CONFIDENT_ERROR = 0.15


def confident_max_ratio(error: float = CONFIDENT_ERROR, level: float = LEVEL) -> float:
    """The widest interval (hi / lo) whose calibrated errors average at most ``error``.

    For log errors e ~ N(0, s^2), the interval's half-width in log space is q = z s, with z the
    standard normal's (1 + level) / 2 quantile, and E|e| = s sqrt(2 / pi): E|e| = q sqrt(2 / pi) / z
    (0.62 q at 80%). E|e| <= error gives q <= error z / sqrt(2 / pi), and hi / lo = e^(2q).
    """
    z = NormalDist().inv_cdf((1.0 + level) / 2.0)
    return math.exp(2.0 * error * z / math.sqrt(2.0 / math.pi))


#: An answer is confident only where its interval spans at most this factor (hi / lo), about
#: 1.62 (a factor 1.27 either way: 79-127 mL for 100 mL), and it has no warning. Its interval's
#: held-out errors then average 15% or less.
CONFIDENT_MAX_RATIO = confident_max_ratio()


def conformal_quantile(residuals: np.ndarray, level: float = LEVEL) -> float:
    """The ``ceil((n + 1) level)``-th smallest residual; inf where n is too small for ``level``."""
    r = np.sort(np.asarray(residuals, dtype=float)[np.isfinite(residuals)])
    rank = math.ceil((len(r) + 1) * level)
    return float(r[rank - 1]) if 0 < rank <= len(r) else math.inf


def _stratum(residuals: np.ndarray, level: float) -> dict:
    q = conformal_quantile(residuals, level)
    return {"photos": int(np.isfinite(residuals).sum()), "log_q": None if math.isinf(q) else round(q, 5)}


def log_residuals(predictions: pd.DataFrame) -> np.ndarray:
    """``|log(V_est / V_true)|`` of each row with both volumes positive."""
    est = pd.to_numeric(predictions.V_est_ml, errors="coerce").to_numpy(dtype=float)
    true = pd.to_numeric(predictions.gt_volume_ml, errors="coerce").to_numpy(dtype=float)
    with np.errstate(divide="ignore", invalid="ignore"):
        r = np.abs(np.log(est / true))
    return np.where((est > 0) & (true > 0), r, np.nan)


def _blended(predictions: pd.DataFrame, column: str = "blended") -> np.ndarray:
    """A blend's rows whose reference part (or, ``plate_blended``, plate part) was used (read from CSV as text)."""
    if column not in predictions:
        return np.zeros(len(predictions), bool)
    return predictions[column].astype(str).str.lower().eq("true").to_numpy()


def fit_interval(predictions: pd.DataFrame, level: float = LEVEL) -> dict:
    """The interval's quantiles from held-out ``predictions`` (``V_est_ml``, ``gt_volume_ml``, and
    ``blended`` for a blend): for all photos, and for those with and without a reference object;
    where a ``plate_blended`` column flags photos blended with the plate part
    (:mod:`realscale.plate_share`), for those as a stratum of their own (``plate``), apart from
    the photos without either (``no_reference``)."""
    r = log_residuals(predictions)
    fit = {"level": level, "all": _stratum(r, level)}
    if "blended" in predictions:
        blended, plate = _blended(predictions), _blended(predictions, "plate_blended")
        alone = ~blended & ~plate
        if min(np.isfinite(r[blended]).sum(), np.isfinite(r[alone]).sum()) >= MIN_PHOTOS:
            fit["reference"] = _stratum(r[blended], level)
            fit["no_reference"] = _stratum(r[alone], level)
        if "plate_blended" in predictions:
            fit["plate"] = _stratum(r[plate], level) if np.isfinite(r[plate]).sum() >= MIN_PHOTOS else {
                "photos": int(np.isfinite(r[plate]).sum()), "log_q": None}
    return fit


def coverage(fit: Mapping, predictions: pd.DataFrame) -> float:
    """The share of ``predictions``' photos inside their interval (NaN without any)."""
    r = log_residuals(predictions)
    if "reference" in fit and "blended" in predictions:
        blended = _blended(predictions)
        q = np.where(blended, _q(fit["reference"]), _q(fit["no_reference"]))
        if "plate" in fit:
            q = np.where(_blended(predictions, "plate_blended"), _q(fit["plate"]), q)
    else:
        q = np.full(len(r), _q(fit["all"]))
    keep = np.isfinite(r)
    return float(np.mean(r[keep] <= q[keep])) if keep.any() else math.nan


def _q(stratum: Mapping) -> float:
    return math.inf if stratum.get("log_q") is None else float(stratum["log_q"])


def answer_interval(calibration: Mapping, volume_ml: float, source: str, with_reference: bool, method: str = "",
                    top_weight: float = 0.0, with_plate: bool = False) -> dict:
    """The interval of an answer of ``volume_ml`` whose ``volume_source`` is ``source``, of
    ``method``, from the calibration (``{"model": fit, "typical_portion": fit}``, and
    ``"two_view"``: the two-photo method's fit for a two-photo answer). ``with_reference``: a
    blend's reference part was used; ``with_plate``: its plate part (a calibration without that
    stratum gives no interval). A two-photo
    answer blended with the top photo's own volume (``top_weight`` > 0) takes the wider of the two
    intervals: a weighted mean of two log errors is no larger than the larger of them."""
    if source == "typical portion":
        fit, stratum = calibration["typical_portion"], "all"
        basis = "the typical_portion baseline's held-out photos"
    elif method in TWO_PHOTO_METHODS and "two_view" in calibration:
        # a two-photo baseline's fit is per item; pairwise_two_view_coin's photos with both views blended
        fit = calibration["two_view"]
        stratum = "reference" if "reference" in fit else "all"
        basis = f"{method}'s held-out training " + ("items" if method in TWO_PHOTO_BASELINES else "photos")
        if top_weight > 0:
            top = answer_interval(calibration, volume_ml, source, with_reference, with_plate=with_plate)
            if top["interval_ml"] is None or top["interval_ml"][1] > volume_ml * math.exp(_q(fit[stratum])):
                return {**top, "interval_basis": f"the wider of {basis} and the top photo's: {top['interval_basis']}"}
    elif with_plate:
        fit, stratum = calibration["model"], "plate"
        basis = "the model's held-out training photos blended with the plate part"
        if stratum not in fit:
            return {"interval_ml": None, "interval_level": fit["level"], "interval_basis": f"none of {basis}"}
    else:
        fit = calibration["model"]
        stratum = ("reference" if with_reference else "no_reference") if "reference" in fit else "all"
        basis = f"the model's held-out training photos ({stratum.replace('_', ' ')})" if stratum != "all" else "the model's held-out training photos"
    q = _q(fit[stratum])
    if math.isinf(q):
        return {"interval_ml": None, "interval_level": fit["level"], "interval_basis": f"too few of {basis} ({fit[stratum]['photos']})"}
    return {
        "interval_ml": [round(volume_ml / math.exp(q), 1), round(volume_ml * math.exp(q), 1)],
        "interval_level": fit["level"],
        "interval_basis": f"{basis}: {fit[stratum]['photos']} photos, cross-validated",
    }


def narrow_enough(interval_ml) -> bool:
    """Whether an interval spans at most :data:`CONFIDENT_MAX_RATIO`."""
    return bool(interval_ml) and interval_ml[0] > 0 and interval_ml[1] / interval_ml[0] <= CONFIDENT_MAX_RATIO


def with_interval(answer: Mapping, calibration: Mapping | None) -> dict:
    """The answer with its interval (volume, and mass and kcal in proportion), and ``confident``
    only where it has no warning and its interval is :func:`narrow_enough`; a wide or missing
    interval is a warning of its own."""
    parts = list((answer.get("parts") or {}).values())
    with_reference = len(parts) > 1 and parts[1] is not None  # a blend's reference part was used
    with_plate = (answer.get("parts") or {}).get(PLATE_PART) is not None
    if calibration is None:
        found = {"interval_ml": None, "interval_level": LEVEL, "interval_basis": "none: the model comes without interval.json"}
    else:
        found = answer_interval(calibration, answer["volume_ml"], answer.get("volume_source", "model"), with_reference,
                                answer.get("method", ""), top_weight=answer.get("two_photo_top_weight") or 0.0,
                                with_plate=with_plate)
    out = {**answer, **found}
    interval, warnings = found["interval_ml"], list(answer["warnings"])
    if interval:
        ratio = [v / answer["volume_ml"] for v in interval]
        for key in ("mass_g", "kcal"):
            if answer.get(key) is not None:
                out[f"{key}_interval"] = [round(answer[key] * r, 1) for r in ratio]
    if not interval:
        warnings.append(f"no {found['interval_level']:.0%} interval ({found['interval_basis']}): the number's uncertainty is not known")
    elif not narrow_enough(interval):
        warnings.append(
            f"the {found['interval_level']:.0%} interval, {interval[0]:.0f}-{interval[1]:.0f} mL, spans more than a "
            f"factor {CONFIDENT_MAX_RATIO:.2f}, the spread of errors that average over {CONFIDENT_ERROR:.0%}"
        )
    out["warnings"], out["confident"] = warnings, not warnings
    return out
