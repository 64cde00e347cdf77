"""Cross-validation over the training items: each method's held-out figure (choose methods and
settings here, then score the test split once), and the held-out photos that calibrate an
estimate's interval."""

from realscale import versions
from realscale.methods import BASELINE_METHODS, BLEND_METHODS, LEARNED_METHODS


# Choosing settings without the test split: k-fold CV over the training items, e.g.
#   snakemake -j2 results/cv/efficientnet-lite0/silhouette/pairwise_two_view.json --config ...
rule cross_validate:
    input:
        unpack(study_inputs),
    output:
        predictions="results/cv/{encoder}/{recon}/{method}.csv",
        summary="results/cv/{encoder}/{recon}/{method}.json",
    log:
        "logs/cv/{encoder}/{recon}/{method}.log",
    wildcard_constraints:
        method="|".join(LEARNED_METHODS),
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/cross_validate.py"),
        train=train_settings,
        folds=config["cross_validate"]["folds"],
        views=config["predict"]["views"],
        feature_stats=config["predict"]["feature_stats"],
        render=config["render"],
        seed=SEED,
        recon_frames=config["reconstruct"]["frames"],
        version=versions.MODEL,
    script:
        "../workflow_scripts/cross_validate.py"


# The baselines' CV in the same folds (a method's train.seed deals them, the shared one here).
rule cross_validate_baseline:
    input:
        unpack(baseline_inputs),
    output:
        predictions="results/cv/baselines/{method}.csv",
        summary="results/cv/baselines/{method}.json",
    log:
        "logs/cv/baselines/{method}.log",
    wildcard_constraints:
        method="|".join(BASELINE_METHODS),
    localrule: True
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/cross_validate_baseline.py"),
        seed=SEED,
        folds=config["cross_validate"]["folds"],
        fold_seed=config["train"]["seed"],
        recon_frames=config["reconstruct"]["frames"],
    script:
        "../workflow_scripts/cross_validate_baseline.py"


rule cross_validate_blend:
    input:
        learned=lambda wildcards: f"results/cv/{wildcards.encoder}/{wildcards.recon}/{BLEND_METHODS[wildcards.method][0]}.csv",
        reference=lambda wildcards: f"results/cv/baselines/{BLEND_METHODS[wildcards.method][1]}.csv",
    output:
        predictions="results/cv/{encoder}/{recon}/{method}.csv",
        summary="results/cv/{encoder}/{recon}/{method}.json",
    log:
        "logs/cv/{encoder}/{recon}/{method}.log",
    wildcard_constraints:
        method="|".join(BLEND_METHODS),
    localrule: True
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/cross_validate_blend.py"),
        folds=config["cross_validate"]["folds"],
    script:
        "../workflow_scripts/cross_validate_blend.py"


# Every evaluated method's CV figure on the training items, best first: choose a method (and
# its settings) here, then score the test split once with results/metrics.csv.
rule cv_table:
    input:
        summaries=lambda wildcards: PLAN.cv_summary_files(),
    output:
        table="results/cv_summary.csv",
    log:
        "logs/cv_table.log",
    localrule: True
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/cv_table.py"),
    script:
        "../workflow_scripts/cv_table.py"


# The estimates' own model (rule train_for_estimates) cross-validated with its own settings: the
# held-out photos of its interval.
use rule cross_validate as cross_validate_for_estimates with:
    input:
        unpack(estimate_study_inputs),
    output:
        predictions="results/cv/{encoder}/{recon}/for_estimates/{method}.csv",
        summary="results/cv/{encoder}/{recon}/for_estimates/{method}.json",
    log:
        "logs/cv/{encoder}/{recon}/for_estimates/{method}.log",
    params:
        train=estimate_train_settings,


# The baselines in the estimates' folds: on what the estimates fit on (estimate.train_items);
# where that is the main job's split, the main job's own baseline CV serves.
ESTIMATE_BASELINE_CV = "results/cv/baselines/" + (
    "for_estimates/" if PLAN.estimates_fit_every_item else ""
)


use rule cross_validate_baseline as cross_validate_baseline_for_estimates with:
    input:
        unpack(lambda wildcards: baseline_inputs(wildcards, ESTIMATE_ITEM_SHEET)),
    output:
        predictions="results/cv/baselines/for_estimates/{method}.csv",
        summary="results/cv/baselines/for_estimates/{method}.json",
    log:
        "logs/cv/baselines/for_estimates/{method}.log",


use rule cross_validate_blend as cross_validate_blend_for_estimates with:
    input:
        learned=lambda wildcards: f"results/cv/{wildcards.encoder}/{wildcards.recon}/for_estimates/{BLEND_METHODS[wildcards.method][0]}.csv",
        reference=lambda wildcards: f"{ESTIMATE_BASELINE_CV}{BLEND_METHODS[wildcards.method][1]}.csv",
        # the photos without a reference object that an estimate blends with the plate part
        plate=lambda wildcards: (
            ["results/cv/plate_share/held_out.csv"]
            if plate_share_on() and wildcards.method == ESTIMATE_METHOD
            else []
        ),
    output:
        predictions="results/cv/{encoder}/{recon}/for_estimates/{method}.csv",
        summary="results/cv/{encoder}/{recon}/for_estimates/{method}.json",
    log:
        "logs/cv/{encoder}/{recon}/for_estimates/{method}.log",


rule calibrate_interval:
    """An estimate's volume interval (realscale.interval): conformal quantiles of the held-out
    photos' log errors, of the estimate method (scope main: the main job's model; for_estimates:
    the estimates' own) and of the typical_portion baseline."""
    input:
        model=lambda wildcards: f"results/cv/{wildcards.encoder}/{wildcards.recon}/"
        + ("for_estimates/" if wildcards.scope == "for_estimates" else "")
        + f"{wildcards.method}.csv",
        typical=lambda wildcards: (
            ESTIMATE_BASELINE_CV
            if wildcards.scope == "for_estimates"
            else "results/cv/baselines/"
        )
        + "typical_portion.csv",
    output:
        interval="results/intervals/{encoder}/{recon}/{scope}/{method}.json",
    log:
        "logs/intervals/{encoder}/{recon}/{scope}/{method}.log",
    wildcard_constraints:
        scope="main|for_estimates",
    localrule: True
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/calibrate_interval.py"),
    script:
        "../workflow_scripts/calibrate_interval.py"
