# ECUSTFD's real phone photos (Liang & Li 2017, arXiv:1705.07632): 19 foods on a plate beside
# a 1-yuan coin, top and side views, measured volumes. Run on top of the default config:
#   snakemake -j2 results/metrics.csv --configfile config/ecustfd.yaml \
#       --config 'dataset={"ecustfd": {"root": "/path/to/ECUSTFD-resized-"}}'
# (or clone it beside this repository, where root below points). The dataset's own trainval/test split is used. Masks are GrabCut from
# the dataset's food boxes, made when the photos are staged (segment.method: provided).
# Training settings below were chosen on validation items held out of trainval
# (docs/datasets.md, "ECUSTFD"); no choice looked at the test items.

dataset:
  adapter: ecustfd
  frames_per_item: 4
  ecustfd:
    root: ../ECUSTFD-resized-  # a clone beside this repository; or set it with --config

segment:
  method: provided

evaluate:
  methods:
    - dataset_mean
    - category_mean
    - typical_portion
    - coin_prior
    - coin_ridge
    - coin_two_view
    - plate_prior_nominal
    - plate_prior_true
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

train:
  val_fraction: 0.2
  patience: 15
  weight_decay: 1.0e-4
  dropout: 0.3
  feature_noise: 0.1
  # The category-prior methods, chosen by 5-fold item-wise CV on the 75 trainval items (per-photo
  # MAPE; benchmarks/cv_train.py): no validation hold-out, 60 epochs at lr 1e-3, strong feature
  # noise and weight decay, so that the model leans on the coin-scaled cues. pairwise_prior
  # 18.2% -> 16.2%, pairwise_two_view 18.4% -> 15.0% (seed 1: 15.3%); coin_two_view's ridge
  # scores 15.3% in the same kind of CV (docs/datasets.md, "ECUSTFD").
  # pairwise_two_view, by the same CV with folds stratified by category (two draws, two seeds
  # each): hidden layers of 64 and 32, not 512 and 256, 14.2% -> 13.4%; an ensemble of 5 of
  # those 13.3%.
  methods:
    pairwise_prior: &prior_relative {val_fraction: 0.0, epochs: 60, lr: 1.0e-3, feature_noise: 10.0, weight_decay: 1.0e-3}
    pairwise_two_view: {<<: *prior_relative, hidden: [64, 32], ensemble: 5}

# A bare photo's food: the found box prompts GrabCut. Chosen on the later shots of trainval items
# (IoU >= 0.7 with the annotated box in 97% of them, against 73% for GrabCut without a box).
estimate:
  segment: learned
