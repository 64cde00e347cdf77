# Sim-to-real: train on the embedded synthfood, test on every ECUSTFD item (real phone photos).
#   snakemake -j2 results/metrics.csv --configfile config/sim2real.yaml \
#       --config 'dataset={"ecustfd": {"root": "/path/to/ECUSTFD-resized-"}}'
# ECUSTFD keeps config/ecustfd.yaml's 4 photos per item (2 top, 2 side), so this run shares
# that run's staged photos, masks, renders and features; synthfood is then photographed 4
# times per item too (the main job takes 3). ECUSTFD's masks are box-prompted GrabCut.
# The training split is synthfood's, so category_mean knows a category only where ECUSTFD's
# food is one of synthfood's (apple, orange, lemon, egg, banana; the rest get the dataset
# mean); typical_portion needs no training data (config/foods.csv has every ECUSTFD food).

dataset:
  frames_per_item: 4
  train_dataset: synthfood
  test_dataset: ecustfd
  ecustfd:
    root: ../ECUSTFD-resized-  # a clone beside this repository; or set it with --config

segment:
  method: provided

evaluate:
  methods:
    - dataset_mean
    - category_mean
    - typical_portion
    - image_direct
    - image_only
    - render_only
    - pairwise
    - pairwise_geom
  ablation_views: [12]
