"""Each part of a bare photo's estimate: what the user put beside the photo, else what was found.

The answer records which it was (``source``: ``given``, ``found``, or why neither), so that a
user sees why the number is what it is.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Mapping, Sequence

import numpy as np

from ..errors import ConfigError
from ..estimate.given import Reference, read_category, read_reference
from ..io import load_image, load_npy, read_json
from ..references import box_measure_px
from ..segment.boxes import parse_box, scaled_box
from ..segment.plates import SIDE_VIEW_ASPECT
from .category import CategoryProbe, look_features
from .view import plate_axes_px

#: The diameters (m) of the plates food is served on, from a saucer to a charger (about 0.15 to
#: 0.33 m), with a margin either way. A disc under whose scale the photo's plate falls outside
#: them is not the coin: on ECUSTFD's trainval top photos the coin's scale puts the plate at
#: 0.18-0.24 m, a false disc's at 0.52 m or more (docs/experiments.md#a-coin-checked-against-the-plate).
PLATE_DIAMETER_M = (0.12, 0.40)
#: The coin finder's score below which its best disc is not checked against the plate (nor named
#: where no plate can check it). A coin-sized disc on the food or the plate often passes the
#: plate's test: on ECUSTFD trainval photos with their coin painted out, 36 of 90 took a false
#: coin, scoring 0.35-0.89, while the coins of the same photos scored 0.75-1.0
#: (docs/experiments.md#a-coin-checked-against-the-plate-on-photos-without-a-coin).
MIN_DISC_SCORE = 0.8


@dataclass(frozen=True)
class ScaleObject:
    """The object of known size that sets the scale, if any, and where it came from."""

    reference: Reference | None
    # "given" (<name>.ref.txt), "found" (the coin or card detector), "plate_checked" (the coin
    # detector's best disc, checked against the plate: plate_checked_coin), "unchecked" (no
    # scale: a best disc that no plate could check, in found["disc"]) or "none"
    source: str
    score: float | None = None
    found: dict = field(default_factory=dict)  # a found card's quad and its scale from the quad

    def to_dict(self) -> dict | None:
        if self.reference is None:
            return None
        ref = self.reference
        return {"name": ref.name, "box": ref.box, "size_m": ref.size_m, "source": self.source, "score": self.score, **self.found}


def scale_object(
    ref_file: str | None,
    coins_json: str | None,
    references: Mapping,
    coin_object: str,
    original_size: Sequence[int],
    photo_size: Sequence[int],
    cards_json: str | None = None,
    card_object: str = "card_id1",
) -> ScaleObject:
    """``<name>.ref.txt`` where given; else the best coin found (taken to be ``coin_object``) or
    the best card found (``card_object``), whichever scored higher (each cleared its own threshold)."""
    given = read_reference(ref_file, references, original_size, photo_size)
    if given is not None:
        return ScaleObject(given, "given")
    coins = read_json(coins_json, "found coins")["coins"] if coins_json else []
    cards = read_json(cards_json, "found cards")["cards"] if cards_json else []
    if cards and (not coins or float(cards[0]["score"]) > float(coins[0]["score"])):
        return _found(cards[0], card_object, references, "find.card_object", _quad_scale)
    if not coins:
        return ScaleObject(None, "none")
    return _found(coins[0], coin_object, references, "find.coin_object")


def plate_diameter_px(plate_mask: np.ndarray) -> float | None:
    """The diameter (pixels) of a plate seen from above: its fitted ellipse's major axis (its rim
    less where the photo crops it). None without a plate, or where the ellipse is flat: seen from
    the side, the plate's mask is often a part of it, and its width no measure."""
    axes = plate_axes_px(plate_mask)
    if axes is None:
        return None
    major, minor = axes
    return major if minor >= SIDE_VIEW_ASPECT * major else None


def discs(coins_json: str, coin) -> list[tuple[Reference, float]]:
    """The coin finder's best scoring discs in its file (its ``candidates``, whatever their
    score), best first, each taken for ``coin`` (a row of the reference objects), with its score."""
    candidates = read_json(coins_json, "found coins").get("candidates", [])
    return [(found_reference(disc, coin.name, float(coin.size_m)), float(disc["score"])) for disc in candidates]


def best_disc(coins_json: str, coin) -> tuple[Reference, float] | None:
    """The first of :func:`discs`; None where the file lists none."""
    return next(iter(discs(coins_json, coin)), None)


def plate_checked_coin(scale: ScaleObject, coins_json: str | None, plate_mask: str, coin,
                       log=lambda message: None, sizes: tuple[Sequence[int], Sequence[int]] | None = None,
                       ) -> tuple[ScaleObject, list[str]]:
    """``scale`` where it holds an object or no coin is sought (``coin``, find.coin_object's row
    of the reference objects, None). Else the coin finder's best disc (its file's
    ``candidates``, from a detector not trusted on its own) taken for ``coin`` where it scores
    at least :data:`MIN_DISC_SCORE` and, under that disc's scale, the plate seen from above
    (``plate_mask``) measures a plate's diameter (:data:`PLATE_DIAMETER_M`), with a warning
    that says so; else ``scale`` as it was.

    Where no plate seen from above can check the disc, the disc sets no scale, but ``scale``
    comes back as :func:`unchecked_disc`'s record with a warning that tells the user how to
    confirm it; ``sizes`` (the original and the prepared photo's width, height) give its box in
    the original photo's pixels, as ``<name>.ref.txt`` takes it."""
    if scale.reference is not None or coin is None or not coins_json:
        return scale, []
    best = best_disc(coins_json, coin)
    if best and best[1] < MIN_DISC_SCORE:
        log(f"no coin checked against the plate: the best disc, at {best[0].box}, scores {best[1]:.2f} (under {MIN_DISC_SCORE})")
        return scale, []
    plate_px = plate_diameter_px(load_image(plate_mask, mode="L") > 127) if best else None
    if plate_px is None:
        log("no coin checked against the plate: " + ("no plate seen from above" if best else "no disc"))
        return unchecked_disc(best, coin, sizes) if best else (scale, [])
    reference, score = best
    plate_m = plate_px * float(coin.size_m) / box_measure_px(parse_box(reference.box), "disc")
    low, high = PLATE_DIAMETER_M
    if not low <= plate_m <= high:
        log(f"the best disc at {reference.box} is no coin: it makes the plate {plate_m:.2f} m across")
        return scale, []
    log(f"the best disc at {reference.box} is the coin: it makes the plate {plate_m:.2f} m across")
    warning = (
        f"the coin is the best disc of a coin finder not trusted on its own, taken for a {coin.name} because "
        f"under its scale the plate is {plate_m:.2f} m across (plates are {low:g}-{high:g} m): put a "
        "<name>.ref.txt beside the photo to be sure"
    )
    return ScaleObject(reference, "plate_checked", score, {"plate_diameter_m": round(plate_m, 3)}), [warning]


def unchecked_disc(best: tuple[Reference, float], coin, sizes: tuple[Sequence[int], Sequence[int]] | None) -> tuple[ScaleObject, list[str]]:
    """No scale (source ``unchecked``), with the coin finder's best disc (``best``: its reference
    taken for ``coin``, and its score) in ``found["disc"]``, and a warning that names the line of
    ``<name>.ref.txt`` that would make it the coin: the box in the original photo's pixels where
    ``sizes`` (original, prepared) are known, else in the prepared photo's."""
    reference, score = best
    box = parse_box(reference.box)
    if sizes is not None:
        original, prepared = sizes
        box = scaled_box(box, prepared, original)
    line = f"{coin.name} {','.join(str(int(round(v))) for v in box)}"
    warning = (
        f"a disc that may be a {coin.name} lies at {reference.box} of the prepared photo (the coin finder's best, "
        f"score {score:.2f}), but no plate seen from above could check it, so it sets no scale: if it is one, "
        f"write '{line}' in <name>.ref.txt beside the photo"
    )
    disc = {"name": coin.name, "box": reference.box, "score": round(score, 4), "ref_line": line}
    return ScaleObject(None, "unchecked", score, {"disc": disc}), [warning]


def _quad_scale(best: dict, size_m: float) -> dict:
    """A card's quad beside its box, and the scale its quad's longest side gives (metres per pixel)."""
    long_side = float(best.get("long_side_px") or 0.0)
    return {"quad": best.get("quad"), "long_side_px": long_side, "metres_per_pixel_quad": size_m / long_side if long_side > 0 else None}


def _found(best: dict, name: str, references: Mapping, setting: str, extra=None) -> ScaleObject:
    """The found object ``best`` (its box and score) taken to be ``name`` of ``references``."""
    if name not in references:
        raise ConfigError(f"{setting} {name!r} is not in the reference-object table ({', '.join(sorted(references))})")
    size_m = float(references[name].size_m)
    found = extra(best, size_m) if extra else {}
    return ScaleObject(found_reference(best, name, size_m), "found", float(best["score"]), found)


def found_reference(best: dict, name: str, size_m: float) -> Reference:
    """A finder's object (``{"box": [x0, y0, x1, y1], ...}``) taken to be ``name`` of ``size_m``."""
    return Reference(name, ",".join(f"{v:.1f}" for v in best["box"]), size_m)


@dataclass(frozen=True)
class Category:
    name: str  # "" when unknown
    source: str  # "given" (<name>.txt), "found" (the probe), "unknown" (the probe was unsure) or "default"
    top: tuple = ()  # the probe's top-k guesses, {"category", "probability"} each

    def to_dict(self) -> dict:
        return {"name": self.name, "source": self.source, "top": list(self.top)}


def _probe_guess(probe: CategoryProbe, photo_feature: str | None, look: tuple[str, str] | None) -> dict | None:
    """The probe's guess from what it reads: the photo's feature, or the look of (photo, mask)."""
    if probe.features == "look":
        if look is None:
            return None
        feature = look_features(load_image(look[0], mode="RGB"), load_image(look[1], mode="L") > 127)
        return probe.guess(feature) if feature is not None else None
    return probe.guess(np.asarray(load_npy(photo_feature), dtype=np.float64).reshape(-1)) if photo_feature else None


def food_category(
    category_file: str | None,
    probe_json: str | None,
    photo_feature: str | None,
    default: str,
    box_guess: dict | None = None,
    food: int = 1,
    look: tuple[str, str] | None = None,
) -> Category:
    """The ``food``-th line of ``<name>.txt`` where given; else the probe's best guess when it is sure enough; else
    ``default`` (estimate.category), recorded as such; the probe's guesses are kept either way.

    ``box_guess``, the box category probe's guess for this food (:mod:`.food`), takes the place
    of a probe of the whole photo's feature: it tells apart the foods of one photo, and it was
    the better of the two in cross-validation on ECUSTFD's trainval photos. A probe of the look
    of the food's own mask (``find.category_features: look``; ``look``, the (photo, mask) files)
    tells them apart too, and carries over from synthfood to real photos where the box probe's
    encoder features do not (docs/experiments.md#the-look-probe-for-found-foods), so it takes
    the box guess's place."""
    fitted = read_json(probe_json, "category probe") if probe_json else None
    usable = fitted is not None and fitted["model"] is not None
    probe = CategoryProbe.from_dict(fitted) if usable else None
    guess = box_guess
    if probe is not None and (guess is None or probe.features == "look"):
        guess = _probe_guess(probe, photo_feature, look) or box_guess
    top = tuple(guess["top"]) if guess is not None else ()
    given = read_category(category_file, "", food)
    if given:
        return Category(given, "given", top)
    if guess is not None and guess["category"]:
        return Category(guess["category"], "found", top)
    return Category(default, "default" if default else "unknown", top)
