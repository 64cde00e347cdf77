"""Every evaluated method, declared once: its kind, inputs, target, needs and parts.

The rules, the model, the baselines and the plan read :data:`TABLE` through the views below;
the config schema's method lists and the docs' table of methods are written from it
(:mod:`realscale.derived`).
Adding a method is a row here and the code that computes it. Standard library only: the
Snakefile reads it while building the DAG.
"""

from __future__ import annotations

from dataclasses import dataclass

#: A learned model's input blocks: the photo's features f(x), its renders' f(r_i), the mask's
#: geometric cues, and the item's coin-scaled extent from the top and the side.
BLOCKS = ("photo", "render", "geom", "two_view")
#: A learned model's target: v = V_gt / V_recon, v = V_gt / V_prior, or V_gt itself (mL).
TARGETS = ("recon_scale", "prior_scale", "volume")
#: What a method needs of a photo: a coin (a reference object of kind coin), a plate, or its item's
#: top and side photos.
NEEDS = ("coin", "plate", "two_views")


@dataclass(frozen=True)
class Method:
    name: str
    kind: str  # learned (scale_model), baseline (baselines.run_baseline) or blend (blend)
    about: str  # one line for the docs' table
    blocks: tuple[str, ...] = ()  # learned: its input blocks (BLOCKS)
    target: str = ""  # learned: what it predicts (TARGETS)
    needs: tuple[str, ...] = ()  # NEEDS; a blend needs what its reference part needs
    parts: tuple[str, str] = ()  # blend: (learned method, reference baseline), averaged in log space
    estimates: bool = False  # offered as estimate.method for a user's photo
    two_photos: bool = False  # offered as estimate.two_photo.method for a photo with a side photo
    upper_bound: bool = False  # sees what a user would not have; tables flag it
    paper: bool = False  # the paper's own method or baseline; the others are extensions

    @property
    def reads_recon(self) -> bool:
        """Whether its figure depends on the reconstructor (its renders or V_recon)."""
        return "render" in self.blocks or self.target == "recon_scale"


TABLE: tuple[Method, ...] = (
    Method("image_only", "learned", "f(x) alone", blocks=("photo",), target="recon_scale", paper=True),
    Method("render_only", "learned", "f(r_i) alone", blocks=("render",), target="recon_scale", paper=True),
    Method("pairwise", "learned", "[f(x), f(r_i)]: the Real-Scale Module", blocks=("photo", "render"),
           target="recon_scale", estimates=True, paper=True),
    Method("pairwise_geom", "learned", "pairwise with the mask's, plate's and coin's geometric cues",
           blocks=("photo", "render", "geom"), target="recon_scale", estimates=True),
    Method("pairwise_prior", "learned", "pairwise_geom's inputs, relative to the category's training prior",
           blocks=("photo", "render", "geom"), target="prior_scale"),
    Method("pairwise_ref", "learned", "pairwise_geom's inputs, relative to the photo's coin prior (else the category's)",
           blocks=("photo", "render", "geom"), target="prior_scale"),
    Method("pairwise_two_view", "learned", "pairwise_prior with the item's coin-scaled top and side extent",
           blocks=("photo", "render", "geom", "two_view"), target="prior_scale", needs=("two_views",)),
    Method("image_direct", "learned", "V from f(x) directly (the paper's RGB Est.)", blocks=("photo",),
           target="volume", paper=True),
    Method("dataset_mean", "baseline", "the training items' mean volume", paper=True),
    Method("category_mean", "baseline", "the training items' mean volume per category", paper=True),
    Method("typical_portion", "baseline", "the middle of the category's range in the foods table"),
    Method("coin_prior", "baseline", "coin-scaled food area to the power 1.5, corrected per category and view",
           needs=("coin",)),
    Method("coin_ridge", "baseline", "a ridge on the coin-scaled mask extent", needs=("coin",)),
    Method("coin_two_view", "baseline", "a ridge on the coin-scaled extent of an item's top and side photos",
           needs=("coin", "two_views"), two_photos=True),
    Method("coin_fill", "baseline", "coin-scaled top area × side height × the fill of the food's shape (its meshes)",
           needs=("coin", "two_views"), two_photos=True),
    Method("plate_prior_nominal", "baseline", "the reconstruction scaled by a plate of median size",
           needs=("plate",), paper=True),
    Method("plate_prior_true", "baseline", "the reconstruction scaled by the true plate size",
           needs=("plate",), upper_bound=True, paper=True),
    Method("pairwise_geom_coin", "blend", "pairwise_geom blended with coin_prior (pairwise_geom without a coin)",
           parts=("pairwise_geom", "coin_prior"), estimates=True),
    Method("pairwise_two_view_coin", "blend", "pairwise_two_view blended with coin_two_view",
           parts=("pairwise_two_view", "coin_two_view"), needs=("coin", "two_views"), two_photos=True),
)
BY_NAME: dict[str, Method] = {m.name: m for m in TABLE}


def names(kind: str | None = None, block: str | None = None, target: str | None = None,
          need: str | None = None) -> tuple[str, ...]:
    """The methods of a kind, with an input block, a target or a need, in the table's order."""
    return tuple(
        m.name for m in TABLE
        if (kind is None or m.kind == kind) and (block is None or block in m.blocks)
        and (target is None or m.target == target) and (need is None or need in m.needs)
    )


#: The Real-Scale Module's methods (``scale_model``); each name selects the model's input blocks.
LEARNED_METHODS = names("learned")
#: Learned methods whose input carries the explicit geometric cues (read from the food masks).
GEOM_METHODS = names("learned", block="geom")
#: Learned methods that also read the item's other photos: not single-photo methods.
TWO_VIEW_METHODS = names("learned", block="two_view")
#: Learned methods whose target is relative to a prior volume.
PRIOR_METHODS = names("learned", target="prior_scale")
#: Learned methods without a render block: one prediction per photo.
PHOTO_ONLY_METHODS = tuple(m for m in LEARNED_METHODS if "render" not in BY_NAME[m].blocks)
#: Baselines scaled by a coin (or another reference object of kind "coin") in the photo.
COIN_METHODS = names("baseline", need="coin")
#: Baselines scaled by the plate.
PLATE_METHODS = names("baseline", need="plate")
#: Every non-learned method (``baselines.run_baseline``).
BASELINE_METHODS = names("baseline")
#: Blends: a learned method and a reference-object baseline, averaged in log space per photo.
BLEND_METHODS: dict[str, tuple[str, str]] = {m.name: m.parts for m in TABLE if m.kind == "blend"}
#: What estimate.method may be.
ESTIMATE_METHODS = tuple(m.name for m in TABLE if m.estimates)
#: What estimate.two_photo.method may be: the estimate of a food from its top and side photos.
TWO_PHOTO_METHODS = tuple(m.name for m in TABLE if m.two_photos)
#: The two-photo methods that are baselines: fitted by rule two_photo_fit, and a blend's part.
TWO_PHOTO_BASELINES = tuple(m for m in TWO_PHOTO_METHODS if BY_NAME[m].kind == "baseline")
UPPER_BOUND_METHODS = tuple(m.name for m in TABLE if m.upper_bound)


def docs_table() -> str:
    """The table of methods for docs/method.md (realscale.derived writes it there)."""
    rows = ["| method | kind | what it does | needs | |", "| --- | --- | --- | --- | --- |"]
    for m in TABLE:
        parts = f" of {' and '.join(m.parts)}" if m.parts else ""
        note = "the paper's" if m.paper else "extension"
        note += ", upper bound" if m.upper_bound else ""
        rows.append(f"| `{m.name}` | {m.kind}{parts} | {m.about} | {', '.join(m.needs) or '—'} | {note} |")
    return "\n".join(rows)
