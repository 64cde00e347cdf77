# Embedded default: runs offline on 2 CPU cores (the README's quick start has the time).
# Sized for that budget: 28 categories x 3 items x 3 photos, 12 rig views rendered at
# 128 px (the encoder resizes to 224), and 100 epochs (the paper's 300: config/paper.yaml).
# Every key is documented (with its default) in config/schema.yaml.
# The paper-faithful settings are in config/paper.yaml.

dataset:
  adapter: synthfood
  seed: 0
  test_fraction: 0.25
  frames_per_item: 3
  skip_invalid: false
  reference_objects: config/reference_objects.csv
  synthfood:
    foods_table: config/foods.csv
    # Every food of the foods table, so that the estimates' model has seen each food a user may
    # photograph; see docs/experiments.md#the-foods-of-the-embedded-default
    categories: all
    items_per_category: 3
    item_counts: {}
    photo:
      resolution: 224
      aspect: "1:1"  # "4:3": a phone's frame held in landscape (224 x 168)
      samples: 4
      denoise: true
      distance_m: [0.20, 0.45]
      elevation_deg: [30, 75]
      plate_diameter_m: [0.18, 0.30]
      cutlery: true
      # As people photograph food: overhead, oblique and low side views, a coin of real size in
      # most photos, and a phone camera's exposure, white balance, blur, noise and JPEG.
      views: {oblique: 0.3, top: 0.4, side: 0.3}
      top_elevation_deg: [80, 89.5]
      side_elevation_deg: [10, 25]
      # coins lie beside the food; see docs/experiments.md#coins-beside-the-food
      coins: {probability: 0.7, objects: [coin_cny_1yuan, coin_usd_quarter, coin_eur_1]}
      # a bank card in the coin's place, for training the card finder (docs/estimate.md#a-bank-card)
      cards: {probability: 0.0, objects: [card_id1]}
      sensor: {enabled: true, exposure: [0.75, 1.3], white_balance: 0.08, blur_sigma_px: [0.0, 0.8],
               noise_sigma: [0.0, 4.0], jpeg_quality: [60, 95]}
  # Other datasets (docs/datasets.md); used when adapter, train_dataset or test_dataset names them.
  train_dataset: ""
  test_dataset: ""
  metafood3d:
    root: ""
    workbook: complete_dataset_nutrition_v2.xlsx
    split_file: ""
    test_items: 0
  omniobject3d:
    root: ""
    frames: blender_renders
    mesh_units: mm
    categories: []
    plausible_extent_m: [0.005, 2.0]
    split_file: ""
    test_items: 0
  meshes_csv:
    csv: ""
    units: m
    plausible_extent_m: [0.005, 1.0]
    split_file: ""
    test_items: 0
  photos_csv:
    csv: ""
    split_file: ""
    test_items: 0

segment:
  method: provided
  sam_checkpoint: ""

reconstruct:
  method: silhouette
  frames: 1
  command: ""
  command_cwd: ""
  mesh_glob: "**/*.obj"
  timeout_s: 900
  external_root: ""
  external_ext: ply

render:
  elevations_deg: [-45, 0, 45]
  views: 12
  resolution: 128
  samples: 8  # Cycles samples per rig view; see docs/experiments.md#render-samples
  background: 0.5
  contact_sheet: true
  colour: grey  # the paper's grey views; mesh: the reconstruction's photo colours (docs/method.md#colour)

features:
  encoder: efficientnet-lite0
  weights: ""
  batch_size: 32
  runtime: onnx  # export once, embed without torch; torch: load the model in every job (GPU)

train:
  epochs: 100  # see docs/experiments.md#training-epochs
  batch_size: 64
  lr: 1.0e-4
  step_size: 10
  gamma: 0.7
  hidden: [512, 256]
  dropout: 0.1
  margin: 0.693
  seed: 0
  ensemble: 1  # networks per model (seeds seed, seed + 1, ...), averaged in log space
  weight_decay: 0.0
  val_fraction: 0.0
  patience: 0
  restore_best: true
  feature_noise: 0.0  # see docs/experiments.md#cues-and-noise-of-the-embedded-default
  cues: all  # or a list of realscale.references.GEOM_CUE_NAMES: the cues pairwise_geom sees

cross_validate:
  folds: 5  # results/cv/{encoder}/{recon}/{method}.json: the training items' CV figure of a method

predict:
  views: 12
  feature_stats: train  # test: standardize the image features with the test photos' own statistics

evaluate:
  methods:
    - dataset_mean
    - category_mean
    - image_direct
    - image_only
    - render_only
    - pairwise
    - pairwise_geom
    - plate_prior_nominal
    - plate_prior_true
    - coin_prior
    - pairwise_geom_coin  # pairwise_geom blended with coin_prior (photos with a coin)
  ablation_views: [3, 6, 12]
  extra_encoders: []
  extra_recons: []

find:
  # What a bare photo's estimate finds for itself (rules/find.smk); a file beside the photo overrides each.
  encoder: efficientnet-lite0  # coin crops and food feature maps (a convolutional encoder)
  coin_object: coin_cny_1yuan  # what a found coin is taken to be (config/reference_objects.csv)
  # shape: a disc's rim and evenness, which carry over to real photos (docs/experiments.md#a-coin-by-its-shape)
  coin_features: shape
  coin_l2: 0.1
  coin_min_found_share: 0.8  # a detector that misses more of its own training coins is not used
  card_object: card_id1  # what a found bank card is taken to be (config/reference_objects.csv)
  card_l2: 1.0  # docs/experiments.md#the-card-finders-crop-margin-and-penalty
  food_l2: 0.01
  # look: the food mask's colours and outline, which carry over to real photos (docs/experiments.md#a-foods-category-by-its-look)
  category_features: look
  category_l2: 0.01
  plate_l2: 0.01  # the plate scorer (rule train_plate_finder): a plate is reported only where one is
  # The finders' own synthfood photos (rule finder_shoot_item): coins large enough to learn, cards,
  # and tables without a plate; the coin, card and plate finders train on them beside the run's photos.
  # Off (0 items): see docs/experiments.md#the-finders-own-photos
  shoot:
    items: 0
    frames_per_item: 3
    photo: {resolution: 512, coins: {probability: 0.6}, cards: {probability: 0.3}, plate_probability: 0.7}

estimate:
  segment: grabcut
  plausibility: true  # no scale cue: the category's typical portion; implausible: the range's end
  # no coin trusted by the coin finder: its best disc, where under its scale the plate seen from
  # above is 0.12-0.40 m across (docs/experiments.md#a-coin-checked-against-the-plate)
  coin_plate_check: true
  # no coin or card found: blend the model's number with the food's share of its plate seen from
  # above, a plate taken as synthfood's are (docs/estimate.md#a-plate-as-the-scale)
  plate_share: true
  # the blend's coin_prior takes the correction of the view that the plate's ellipse shows (top,
  # oblique, side), not the mean over all views (docs/experiments.md#a-photos-view-from-its-plate)
  view_from_plate: true
  category: ""
  # pairwise_geom blended with coin_prior where <name>.ref.txt gives a coin; pairwise: the paper's
  # see docs/experiments.md#the-estimates-method
  method: pairwise_geom_coin
  model_dir: ""
  # The estimates' own pairwise_geom, with estimate.train over train; false: the main job's model
  # see docs/experiments.md#the-estimates-own-model-and-the-shape-family-correction
  own_model: true
  # all: every synthfood item trains what estimates use (docs/experiments.md#what-the-estimates-fit-on)
  train_items: all
  train:
    feature_noise: 2.0
    cues: no_plate
  # A photo with a side photo (<name>.side.<ext>) where both show a coin; see
  # docs/experiments.md#the-two-photo-estimates-method
  two_photo:
    method: coin_fill
    # the answer: the two-photo volume blended with the top photo's own (geometric mean at this
    # weight; 0: the two-photo volume alone); docs/experiments.md#the-top-photo-beside-the-pair
    top_weight: 0.5
    # pairwise_two_view_coin's learned part, over estimate.train: config/sim2real.yaml's settings
    train: {val_fraction: 0.0, epochs: 60, lr: 1.0e-3, feature_noise: 10.0, weight_decay: 1.0e-3, ensemble: 5}
