# Sim-to-real: train on synthfood only, test on every ECUSTFD item (real phone photos).
#   snakemake -j2 results/metrics.csv --configfile config/sim2real.yaml \
#       --config 'dataset={"ecustfd": {"root": "/path/to/ECUSTFD-resized-"}}'
# synthfood is photographed as people photograph food: overhead, oblique and low side views,
# a coin of real size in most photos, a phone camera's exposure, white balance, blur, noise and
# JPEG, and 26 foods of config/foods.csv, 10 items each (the run its tables come from; "all"
# adds grape and fried_dough_twist).
# Settings chosen on ECUSTFD's trainval items, never its test items: see docs/experiments.md#sim-to-real
# ECUSTFD keeps config/ecustfd.yaml's 4 photos per item (2 top, 2 side), so this run shares
# that run's staged photos, masks, renders and features; synthfood is then photographed 4
# times per item too (the main job takes 3). ECUSTFD's masks are box-prompted GrabCut.
# The training split is synthfood's; every ECUSTFD food but grape and fried_dough_twist is one of
# its categories, so category_mean knows them; typical_portion needs no training data.

dataset:
  frames_per_item: 4
  train_dataset: synthfood
  test_dataset: ecustfd
  synthfood:
    categories: [apple, orange, lemon, egg, banana, bread_slice, cheese, bagel, muffin, cookie, sushi_roll,
                 cake_slice, potato, rice_mound, pear, peach, plum, kiwi, mango, tomato, litchi, doughnut,
                 bread, bun, mooncake, sachima]
    items_per_category: 10  # see docs/experiments.md#items-per-food
    photo:
      views: {oblique: 0.3, top: 0.4, side: 0.3}
      side_elevation_deg: [5, 20]  # as measured; the default is [10, 25]
      coins: {probability: 0.8}
      sensor: {enabled: true}
  ecustfd:
    root: ../ECUSTFD-resized-  # a clone beside this repository; or set it with --config

segment:
  method: provided

# Every learned method: no plate cues, strong feature noise on the image features
# see docs/experiments.md#cues-and-feature-noise-across-datasets
train:
  feature_noise: 2.0
  cues: no_plate
  methods:
    # see docs/experiments.md#noise-for-pairwise_ref
    pairwise_ref: {feature_noise: 5.0, epochs: 40}
    # config/ecustfd.yaml's prior-relative settings, as an ensemble of 5 seeds
    # see docs/experiments.md#two-view-training-across-datasets
    pairwise_two_view: {val_fraction: 0.0, epochs: 60, lr: 1.0e-3, feature_noise: 10.0, weight_decay: 1.0e-3,
                        ensemble: 5}

# Standardize the image features with the test photos' own statistics
# see docs/experiments.md#the-test-photos-feature-statistics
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
    - coin_fill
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
