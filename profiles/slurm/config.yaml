# SLURM runs: snakemake --workflow-profile profiles/slurm
# (see README, "Running on SLURM"). Runtime concerns only: no science here.
# Needs snakemake-executor-plugin-slurm (pinned in environment.txt).
executor: slurm
# SLURM jobs queued or running at once.
jobs: 200
# Shared filesystems can be slow to show a job's outputs to the submitting node.
latency-wait: 60
# A failed job (node failure, out of memory, time limit) is resubmitted with more memory
# and time: the resources below grow with `attempt` (1, 2, 3).
retries: 2
rerun-incomplete: true
printshellcmds: true
show-failed-logs: true
scheduler: greedy
# The many small per-item jobs are bundled into few SLURM jobs: every item's chain
# (photos, mask, meshes, renders) is one component of group "items", and N components run
# as one SLURM job (group-components), so 300k renders are some 300k/N submissions.
# Encoder jobs bundle likewise in group "embeddings" (the only per-item GPU jobs).
# (Not --slurm-array-jobs: with plugin 2.6.0 every array task also waits for the first
# task's outputs, so one lost task fails the whole array; see README.)
groups:
  synthfood_item: items
  segment_item: items
  reconstruct: items
  render_views: items
  embed_item: embeddings
group-components:
  items: 20
  embeddings: 50
# A group job runs its jobs side by side up to these limits per SLURM job (local scope:
# they cap each group submission, not the whole workflow); the layers that do not fit
# run one after another and add up their runtimes. gpu: 1 makes a group of encoder jobs
# ask for one GPU and use it in turn.
resources:
  mem_mb: 64000
  cpus_per_task: 8
  gpu: 1
set-resource-scopes:
  cpus_per_task: local
  gpu: local
# Clusters without sacct (no accounting database) follow jobs with squeue instead:
# slurm-status-command: squeue
# Clusters that have no accounts (or that pick a default one) take:
# slurm-no-account: true
default-resources:
  # Set these two for your cluster (or pass --default-resources slurm_partition=...):
  # slurm_partition: "cpu"
  # slurm_account: "my_project"
  mem_mb: "2000*attempt"
  runtime: "30*attempt"
  cpus_per_task: 1
# Threads of the jobs that get several cores (torch's intra-op threads; local runs use 1).
set-threads:
  embed_item: 4
  estimate_embed: 4
  train: 4
  train_for_estimates: 4
set-resources:
  # Per-item runtimes are sums over the item's frames; a group job's time limit adds
  # them up layer by layer, so keep them close to what the jobs take.
  synthfood_item:
    mem_mb: "3000*attempt"
    runtime: "10*attempt"
  segment_item:
    mem_mb: "2000*attempt"
    runtime: "5*attempt"
  reconstruct:
    mem_mb: "4000*attempt"
    runtime: "10*attempt"
  render_views:
    mem_mb: "3000*attempt"
    runtime: "15*attempt"
  # The encoder and training rules are the only ones that ask for a GPU.
  embed_item:
    mem_mb: "8000*attempt"
    runtime: "10*attempt"
    cpus_per_task: 4
    gpu: 1
    # slurm_partition: "gpu"
  estimate_embed:
    mem_mb: "8000*attempt"
    runtime: "30*attempt"
    cpus_per_task: 4
    gpu: 1
    # slurm_partition: "gpu"
  # Reads every item's features into memory, as a train job does.
  study_table:
    mem_mb: "8000*attempt"
    runtime: "30*attempt"
  train: &train
    mem_mb: "16000*attempt"
    runtime: "240*attempt"
    cpus_per_task: 4
    gpu: 1
    # slurm_partition: "gpu"
  train_for_estimates: *train
  predict:
    mem_mb: "4000*attempt"
    runtime: "30*attempt"
  evaluate:
    mem_mb: "4000*attempt"
    runtime: "30*attempt"
