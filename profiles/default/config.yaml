# Local runs (used automatically: Snakemake reads profiles/default/ unless told otherwise).
# Runtime concerns only: no science here (that is config/config.yaml).
printshellcmds: true
show-failed-logs: true
rerun-incomplete: true
# The ILP scheduler re-solves on every finished job; with hundreds of short jobs that
# costs more than it saves.
scheduler: greedy
default-resources:
  mem_mb: 2000
  runtime: 30
  # A fixed value: Snakemake's default (twice the input size) stats every input of every
  # job, thousands per training job at dataset scale.
  disk_mb: 1000
set-resources:
  train: &train
    mem_mb: 4000
  train_for_estimates: *train
  study_table: *train
  embed_item:
    mem_mb: 3000
