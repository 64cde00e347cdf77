"""Is an estimate's volume plausible for its food? Where it is not, or where nothing in the photo
has a known size, the answer falls back toward the category's typical portion and says so.

The plausible range is the category's size range in ``config/foods.csv`` turned into volumes
through the category's shape (as :func:`.synthfood.shapes.typical_volume_ml` does for the middle
of the range), widened by ``MARGIN`` on each side. Chosen on ECUSTFD's trainval items: 2 keeps 73 of their 75
measured volumes inside their category's range (1.5 kept 66; the two left out are 50 and 60 mL
mangoes, outside up to 3). This is an extension of the estimate path, not the paper's method:
the answer keeps the model's own number as ``model_volume_ml``.
"""

from __future__ import annotations

from dataclasses import dataclass, replace
from functools import lru_cache
from typing import Sequence

from .foods import FoodSpec
from .synthfood.shapes import typical_volume_ml

#: The range's ends are divided and multiplied by this.
MARGIN = 2.0


@lru_cache(maxsize=None)
def volume_range_ml(spec: FoodSpec, seeds: int = 3) -> tuple[float, float, float]:
    """(low, typical, high) mL of ``spec``: its size range's ends as volumes, widened by
    ``MARGIN``, and the typical portion (the middle of the range)."""

    if spec.size_dim == "volume":
        low, high = spec.size_min, spec.size_max
    else:
        low = typical_volume_ml(replace(spec, size_max=spec.size_min), seeds)
        high = typical_volume_ml(replace(spec, size_min=spec.size_max), seeds)
    return low / MARGIN, typical_volume_ml(spec, seeds), high * MARGIN


@dataclass(frozen=True)
class Plausible:
    volume_ml: float  # the answer's volume
    source: str  # "model", "typical portion" (no scale cue) or "plausible range" (clipped to it)
    range_ml: tuple[float, float] | None  # the plausible range, where the category is known
    warning: str  # why the answer is not the model's number; "" where it is

    def to_dict(self) -> dict:
        return {
            "volume_source": self.source,
            "plausible_range_ml": None if self.range_ml is None else [round(v, 1) for v in self.range_ml],
        }


def plausible_volume(
    volume_ml: float, spec: FoodSpec | None, has_scale_cue: bool, mask_problems: Sequence[str] = ()
) -> Plausible:
    """The answer's volume for the model's ``volume_ml`` of a food of ``spec`` (None: the category
    is unknown, so nothing can be checked); ``has_scale_cue``: the photo shows a plate or a
    reference object; ``mask_problems``: the checks that the food's mask failed (a gap between
    fingers, a sliver), which make the model's number one of something else."""
    if spec is None:
        return Plausible(volume_ml, "model", None, "")
    low, typical, high = volume_range_ml(spec)
    if mask_problems:
        return Plausible(
            typical,
            "typical portion",
            (low, high),
            f"the volume is a typical {spec.category}'s ({typical:.0f} mL), not a measurement: the food's mask "
            f"fails its checks, so the model's {volume_ml:.0f} mL may be of something else",
        )
    if not has_scale_cue:
        return Plausible(
            typical,
            "typical portion",
            (low, high),
            f"the volume is a typical {spec.category}'s ({typical:.0f} mL), not a measurement (the model "
            f"said {volume_ml:.0f} mL with nothing of known size to go by)",
        )
    if low <= volume_ml <= high:
        return Plausible(volume_ml, "model", (low, high), "")
    edge = low if volume_ml < low else high
    return Plausible(
        edge,
        "plausible range",
        (low, high),
        f"the model's {volume_ml:.0f} mL is outside a {spec.category}'s plausible {low:.0f}-{high:.0f} mL: "
        f"the answer is the range's nearest end",
    )
