# Sim-to-real: train on the embedded synthfood, test on every ECUSTFD item (real phone photos).
#   snakemake -j2 results/metrics.csv --configfile config/sim2real.yaml \
#       --config 'dataset={"ecustfd": {"root": "/path/to/ECUSTFD-resized-"}}'
# synthfood keeps the main job's settings (3 photos per item), so this run shares its
# photos, renders and features; ECUSTFD's photos are staged with box-prompted GrabCut masks.
# The training split is synthfood's, so category_mean / typical_portion know synthfood's
# categories only where ECUSTFD's foods are among them (apple, orange, lemon, egg, banana).

dataset:
  train_dataset: synthfood
  test_dataset: ecustfd
  ecustfd:
    root: ../scratch/ecustfd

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
