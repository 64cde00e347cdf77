"""Real-scale single-image 3D reconstruction for food portion estimation.

Main job: snakemake -j2   (rule all: metrics and plots; see README.md)
"""

import gc

from snakemake.utils import min_version, validate

min_version("9.0")


configfile: "config/config.yaml"


validate(config, "config/schema.yaml")


report: "report/workflow.rst"


include: "rules/common.smk"
include: "rules/scheduling.smk"
include: "rules/dataset_inputs.smk"
include: "rules/dataset.smk"
include: "rules/segment.smk"
include: "rules/reconstruct.smk"
include: "rules/render.smk"
include: "rules/features.smk"
include: "rules/train.smk"
include: "rules/cross_validate.smk"
include: "rules/predict.smk"
include: "rules/evaluate.smk"
include: "rules/find_inputs.smk"
include: "rules/find.smk"
include: "rules/estimate_inputs.smk"
include: "rules/estimate.smk"


rule all:
    default_target: True
    input:
        "results/metrics.csv",
        "results/plots/est_vs_gt.png",


# What the parse built (modules, rules, config) lives as long as the run, so the garbage
# collector need not scan it again while the DAG is built and at exit: about 0.5 s of a no-op
# (benchmarks/bench_noop.py).
gc.freeze()
