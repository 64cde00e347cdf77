"""The evaluated methods by name, in one place: the rules, the model and the baselines read these.

Kept free of imports: the Snakefile reads it while building the DAG.
"""

#: The Real-Scale Module's methods (``scale_model``); each name selects the model's input blocks.
LEARNED_METHODS: tuple[str, ...] = (
    "image_only", "render_only", "pairwise", "pairwise_geom", "pairwise_prior", "pairwise_ref", "pairwise_two_view",
    "image_direct",
)
#: Learned methods whose input carries the explicit geometric cues (read from the food masks).
GEOM_METHODS: tuple[str, ...] = ("pairwise_geom", "pairwise_prior", "pairwise_ref", "pairwise_two_view")
#: Learned methods that also read the coin-scaled food extent of the item's top and side photos
#: (its other photos): not single-photo methods, like the coin_two_view baseline.
TWO_VIEW_METHODS: tuple[str, ...] = ("pairwise_two_view",)
#: Learned methods that predict relative to a prior volume, v = V_gt / V_prior (``priors``).
PRIOR_METHODS: tuple[str, ...] = ("pairwise_prior", "pairwise_ref", "pairwise_two_view")
#: Baselines scaled by a coin (or another reference object of kind "coin") in the photo.
COIN_METHODS: tuple[str, ...] = ("coin_prior", "coin_ridge", "coin_two_view")
#: Baselines scaled by the plate: its nominal diameter, or (an upper bound) its true one.
PLATE_METHODS: tuple[str, ...] = ("plate_prior_nominal", "plate_prior_true")
#: Every non-learned method (``baselines.run_baseline``).
BASELINE_METHODS: tuple[str, ...] = ("dataset_mean", "category_mean", "typical_portion", *COIN_METHODS, *PLATE_METHODS)
#: Blends: a learned method and a reference-object baseline, averaged in log space per photo
#: (``blend``). Their errors are nearly independent: one reads the image and its renders, the
#: other the coin-scaled mask area. Equal weights, chosen on ECUSTFD trainval (docs/datasets.md).
#: pairwise_two_view_coin blends the two two-view methods (both read an item's top and side photos).
BLEND_METHODS: dict[str, tuple[str, str]] = {
    "pairwise_geom_coin": ("pairwise_geom", "coin_prior"),
    "pairwise_two_view_coin": ("pairwise_two_view", "coin_two_view"),
}
