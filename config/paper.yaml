# Paper-faithful settings (Vinod et al., "Size Matters"). Use with:
#   snakemake -j2 results/metrics.csv --configfile config/paper.yaml
# Needs CLIP ViT-L/14@336 weights (features.weights, or the hub when online) and is sized
# for a GPU machine or a cluster: 10 frames per item, every frame reconstructed, 75 views.
dataset:
  adapter: synthfood
  seed: 0
  test_fraction: 0.16
  frames_per_item: 10
  synthfood:
    items_per_category: 40
    photo:
      resolution: 336
      samples: 16
  # The paper's splits when these datasets are used: MetaFood3D 535 / 102, OmniObject3D 2,763 / 654.
  metafood3d:
    test_items: 102
  omniobject3d:
    test_items: 654

reconstruct:
  method: silhouette
  frames: all

render:
  elevations_deg: [-45, 0, 45]
  views: 75
  resolution: 336
  samples: 8

features:
  encoder: clip-vit-l-14-336
  batch_size: 64
  runtime: torch  # on a GPU the model itself is faster than onnxruntime on CPU

train:
  # The paper trains for a fixed 300 epochs on every training item: no validation items, no
  # early stopping, no feature noise or weight decay (val_fraction, patience, feature_noise
  # and weight_decay stay at their defaults of 0).
  epochs: 300
  batch_size: 64
  lr: 1.0e-4
  step_size: 10
  gamma: 0.7
  hidden: [512, 256]
  dropout: 0.1

predict:
  views: 25

evaluate:
  ablation_views: [5, 15, 25, 50, 75]
  extra_recons: [oracle]
