# The embedded default's synthfood (28 foods x 3 items x 3 photos, all 84 items for training)
# tested on ECUSTFD's real photos: the run that chose the estimates' settings (estimate.train)
# and coin_prior's shape-family correction on ECUSTFD's trainval items; see
# docs/experiments.md#the-estimates-own-model-and-the-shape-family-correction
#   snakemake -j2 results/metrics.csv --configfile config/embedded_on_ecustfd.yaml
# Test-split figures: results/metrics_by_dataset_split.csv (ECUSTFD's own trainval / test).
# pairwise_geom is trained here with the estimates' settings, so its rows are the estimates'
# model; drop train.methods to score it with train's settings instead.

dataset:
  test_dataset: ecustfd
  ecustfd:
    root: ../ECUSTFD-resized-  # a clone beside this repository; or set it with --config

segment:
  method: provided

train:
  methods:
    pairwise_geom:
      feature_noise: 2.0
      cues: no_plate

predict:
  feature_stats: train  # as an estimate of one photo, which has no test-set statistics

evaluate:
  methods: [dataset_mean, category_mean, typical_portion, coin_prior, coin_ridge, render_only, pairwise,
            pairwise_geom, pairwise_geom_coin]
  ablation_views: [12]
