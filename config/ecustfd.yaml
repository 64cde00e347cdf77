# ECUSTFD's real phone photos (Liang & Li 2017, arXiv:1705.07632): 19 foods on a plate beside
# a 1-yuan coin, top and side views, measured volumes. Run on top of the default config:
#   snakemake -j2 results/metrics.csv --configfile config/ecustfd.yaml \
#       --config 'dataset={"ecustfd": {"root": "/path/to/ECUSTFD-resized-"}}'
# (or clone it beside this repository, where root below points). The dataset's own trainval/test split is used. Masks are GrabCut from
# the dataset's food boxes, made when the photos are staged (segment.method: provided).
# Training settings below were chosen on the trainval items, never the test items:
# see docs/experiments.md#ecustfd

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
    - coin_fill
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

# Shared by every learned method; see docs/experiments.md#ecustfds-shared-training
train:
  val_fraction: 0.2
  patience: 15
  weight_decay: 1.0e-4
  dropout: 0.3
  feature_noise: 0.1
  # The category-prior methods: all training items, long training, strong noise and weight decay
  methods:
    # see docs/experiments.md#prior-relative-training
    pairwise_prior: &prior_relative {val_fraction: 0.0, epochs: 60, lr: 1.0e-3, feature_noise: 10.0, weight_decay: 1.0e-3}
    # see docs/experiments.md#stratified-folds-and-a-smaller-pairwise_two_view
    pairwise_two_view: {<<: *prior_relative, hidden: [64, 32], ensemble: 5}

# A bare photo's food: the food finder's box prompts GrabCut
# see docs/experiments.md#the-food-finder-on-ecustfd
estimate:
  segment: learned
  # A top and a side photo: the learned two-view blend, with the top photo's own volume at a
  # quarter, both chosen by this run's cross-validation on the trainval items
  # (docs/experiments.md#the-two-photo-estimate-trained-on-ecustfd)
  two_photo:
    method: pairwise_two_view_coin
    top_weight: 0.25
    train: {hidden: [64, 32]}  # as pairwise_two_view's above, over config.yaml's


# Finders trained on real photos read the encoder's features
# (docs/experiments.md#a-coin-by-its-shape, docs/experiments.md#a-foods-category-by-its-look)
find:
  category_features: encoder
  coin_features: embedding
  coin_l2: 0.01
