"""An estimate's mass and kcal: its volume times its food's density and energy density
(``config/foods.csv``), and their intervals.

Where the food is named, or a probe that saw real photos recognised it, the mass and kcal
intervals are the volume interval in proportion. Where the food is the guess of a probe that saw
only rendered foods, that guess is wrong more often than right on real photos, and foods differ
in density (0.25-1.1 g/mL) and far more in energy per mL (0.18-4.6 kcal/mL): the guessed food's
density and energy say little. Its mass and kcal intervals are then those of a mixture over the
foods table (:func:`guess_weights`): the probe's top guesses at :data:`PROBE_SHARE`, every food
of the table at the rest, each food's mass or kcal spread as the volume's error. The number
itself stays the guessed food's; a photo with no category (the probe was unsure) gets the
intervals of its top guesses' mixture and no number
(docs/experiments.md#mass-and-kcal-of-a-guessed-food).
"""

from __future__ import annotations

import math
from statistics import NormalDist
from typing import Mapping, Sequence

import numpy as np

#: The probe's top guesses' share of a guessed food's mixture; every food of the foods table
#: shares the rest equally. Chosen by the coverage of the mass and kcal intervals on ECUSTFD
#: trainval photos (docs/experiments.md#mass-and-kcal-of-a-guessed-food).
PROBE_SHARE = 0.75
#: What a food of no mass or energy per mL counts as (its log must be finite).
NEXT_TO_NONE = 1e-6
#: Per food of the table: what one mL of it weighs (g) and holds (kcal).
PER_ML = {"mass_g": lambda spec: spec.density_g_per_ml, "kcal": lambda spec: spec.density_g_per_ml * spec.kcal_per_g}


def energy(volume_ml: float, category: str, foods: Mapping) -> dict:
    """kcal from volume via the category's density and energy density; empty with a reason if unknown."""
    spec = foods.get(category)
    if spec is None:
        reason = f"category {category!r} is not in the foods table" if category else "no category given"
        return {"kcal": None, "mass_g": None, "food": None, "kcal_reason": reason}
    mass_g = volume_ml * spec.density_g_per_ml
    return {
        "kcal": mass_g * spec.kcal_per_g,
        "mass_g": mass_g,
        "food": {
            "category": category,
            "fndds_code": spec.fndds_code,
            "description": spec.fndds_description,
            "density_g_per_ml": spec.density_g_per_ml,
            "kcal_per_g": spec.kcal_per_g,
        },
        "kcal_reason": "",
    }


def guess_weights(top: Sequence[Mapping], foods: Mapping, probe_share: float = PROBE_SHARE) -> dict[str, float]:
    """Each food of ``foods``' weight in a guessed food's mixture: ``probe_share`` spread over the
    probe's ``top`` guesses ({"category", "probability"} each) in proportion to their
    probabilities, the rest equally over every food (all of it where no guess is in the table)."""
    if not foods:
        return {}
    guesses = {str(g["category"]): float(g["probability"]) for g in top if str(g["category"]) in foods and float(g["probability"]) > 0}
    share = probe_share if guesses else 0.0
    total = sum(guesses.values())
    return {name: (1.0 - share) / len(foods) + (share * guesses[name] / total if name in guesses else 0.0) for name in foods}


def guessed_food_weights(category: str, top: Sequence[Mapping], foods: Mapping) -> dict | None:
    """An answer's ``food_weights``: :func:`guess_weights` (rounded) where the guessed ``category``
    is in the foods table, or where there is none but the probe's ``top`` guesses; None otherwise."""
    if category in foods:
        top = top or [{"category": category, "probability": 1.0}]
    elif category or not top:
        return None
    return {name: round(w, 4) for name, w in guess_weights(top, foods).items()}


def mixture_interval(volume_ml: float, log_half_width: float, per_ml: Mapping[str, float], weights: Mapping[str, float],
                     level: float) -> tuple[float, float]:
    """The central ``level`` interval of ``volume_ml`` times a food's ``per_ml`` value, the food
    drawn with ``weights`` and the volume's log error normal with the volume interval's
    ``log_half_width`` at ``level`` (0: the volume taken as exact). A food of no mass or energy
    (a kcal-free drink) counts as :data:`NEXT_TO_NONE` per mL, so the interval reaches down to it."""
    names = [name for name in weights if weights[name] > 0]
    w = np.array([weights[name] for name in names]) / sum(weights[name] for name in names)
    centres = np.log(volume_ml) + np.log([max(per_ml[name], NEXT_TO_NONE) for name in names])
    z = NormalDist().inv_cdf((1.0 + level) / 2.0)
    sigma = max(log_half_width / z, 1e-9)

    def quantile(p: float) -> float:  # bisection on the mixture's CDF, monotone in x
        lo, hi = centres.min() - 10 * sigma, centres.max() + 10 * sigma
        for _ in range(100):
            mid = 0.5 * (lo + hi)
            cdf = float(np.dot(w, [NormalDist(c, sigma).cdf(mid) for c in centres]))
            lo, hi = (mid, hi) if cdf < p else (lo, mid)
        return math.exp(0.5 * (lo + hi))

    return quantile((1.0 - level) / 2.0), quantile((1.0 + level) / 2.0)


def with_guessed_food_intervals(answer: Mapping, foods: Mapping) -> dict:
    """The answer with the mass and kcal intervals of its guessed food's mixture, where it has
    ``food_weights``: a guess of a probe that saw only rendered foods, whose number each interval
    still holds, or no category (no number, the interval alone)."""
    weights = answer.get("food_weights")
    if not weights:
        return dict(answer)
    out = dict(answer)
    interval, volume = answer.get("interval_ml"), answer["volume_ml"]
    half = math.log(interval[1] / volume) if interval and interval[1] > volume > 0 else 0.0
    level = float(answer.get("interval_level") or 0.8)
    for key, per in PER_ML.items():
        lo, hi = mixture_interval(volume, half, {name: per(foods[name]) for name in weights}, weights, level)
        number = answer.get(key)
        out[f"{key}_interval"] = [round(lo, 1), round(hi, 1)] if number is None else [round(min(lo, number), 1), round(max(hi, number), 1)]
    out["energy_basis"] = (
        ("no category, so no single number: " if answer.get("mass_g") is None else "")
        + f"the volume's interval and a mixture over the foods table's {len(weights)} foods: the probe's top guesses "
        f"at {PROBE_SHARE:.0%}, every food at the rest"
    )
    return out
