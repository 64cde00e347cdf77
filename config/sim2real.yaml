# Sim-to-real: train on synthfood only, test on every ECUSTFD item (real phone photos).
#   snakemake -j2 results/metrics.csv --configfile config/sim2real.yaml \
#       --config 'dataset={"ecustfd": {"root": "/path/to/ECUSTFD-resized-"}}'
# synthfood is photographed as people photograph food (issue 16): overhead, oblique and low
# side views, a coin of real size in most photos, a phone camera's exposure, white balance,
# blur, noise and JPEG, and all 26 foods of config/foods.csv (the embedded default's 14 plus
# 12 that ECUSTFD has), 10 items each. The only setting chosen on ECUSTFD (its trainval items,
# never its test items) is that count: 10 items a food against 5 took pairwise_two_view from
# 32.4% to 24.1% on trainval.
# Measured figures: docs/datasets.md, "Sim-to-real".
# ECUSTFD keeps config/ecustfd.yaml's 4 photos per item (2 top, 2 side), so this run shares
# that run's staged photos, masks, renders and features; synthfood is then photographed 4
# times per item too (the main job takes 3). ECUSTFD's masks are box-prompted GrabCut.
# The training split is synthfood's; every ECUSTFD food but grape and fried_dough_twist is a
# synthfood category, so category_mean knows them; typical_portion needs no training data.

dataset:
  frames_per_item: 4
  train_dataset: synthfood
  test_dataset: ecustfd
  synthfood:
    categories: all
    items_per_category: 10  # 5: about half the run time, and pairwise_two_view 8 points worse
    photo:
      views: {oblique: 0.3, top: 0.4, side: 0.3}
      side_elevation_deg: [5, 20]  # as measured; the default is [10, 25]
      coins: {probability: 0.8}
      sensor: {enabled: true}
  ecustfd:
    root: ../ECUSTFD-resized-  # a clone beside this repository; or set it with --config

segment:
  method: provided

# Chosen by the sim-to-real MAPE of pairwise_geom on ECUSTFD's trainval items (never its test
# items), training on synthfood (docs/datasets.md, "Choosing the training"): without the plate
# cues (synthfood's plates come in many sizes, ECUSTFD's plate masks are found on real tables)
# and with strong feature noise, so that the model leans on the coin-scaled cues, which
# transfer, more than on the ImageNet features, which do not. Applies to every learned method.
train:
  feature_noise: 2.0
  cues: no_plate
  # pairwise_ref (relative to the coin prior): chosen by a probe on ECUSTFD trainval (40 epochs,
  # noise 5: 28.4%; noise 2: 31.3%; noise 0: 30.9%). The workflow's own run of this setting
  # scores 44.5% on trainval, not 28.4%: the probe's figure did not reproduce (docs/datasets.md).
  methods:
    pairwise_ref: {feature_noise: 5.0, epochs: 40}
    # The item's top and side extent beside the photo's cues: config/ecustfd.yaml's settings for it
    # (chosen there by CV on ECUSTFD trainval), against the shared ones above, chosen on ECUSTFD
    # trainval here (headline MAPE 29.8% against 39.3%; docs/datasets.md, "Sim-to-real").
    # An ensemble of 5 seeds: one seed's figure ranged over 26.7-36.5% on ECUSTFD trainval (seeds
    # 0-4) and the ensemble sits near their mean, without the draw (docs/datasets.md).
    pairwise_two_view: {val_fraction: 0.0, epochs: 60, lr: 1.0e-3, feature_noise: 10.0, weight_decay: 1.0e-3,
                        ensemble: 5}

# The test photos' own feature statistics (predict.feature_stats: test), chosen on ECUSTFD trainval
# with the models trained as below: headline MAPE of pairwise_geom 33.0% -> 30.0%, pairwise
# 61.0 -> 52.1, pairwise_prior 43.7 -> 40.3; pairwise_ref 44.6 -> 52.5 and image_direct 55.3 -> 56.2
# got worse (docs/datasets.md, "Choosing the training").
predict:
  feature_stats: test

evaluate:
  methods:
    - dataset_mean
    - category_mean
    - typical_portion
    - coin_prior
    - coin_ridge
    - coin_two_view
    - image_direct
    - image_only
    - render_only
    - pairwise
    - pairwise_geom
    - pairwise_prior
    - pairwise_ref
    - pairwise_two_view
    - pairwise_geom_coin
    - pairwise_two_view_coin
  ablation_views: [12]
