"""The Real-Scale Module: an MLP over [f(x), f(r_i)] -> volume scale factor v = V_gt / V_recon."""


rule study_table:
    """Every usable item's photo and render features, V_recon and mask cues in one file, which
    the train, predict and CV jobs read (one input each instead of a few per item)."""
    input:
        unpack(study_table_inputs),
    output:
        table="results/studies/{encoder}/{recon}.npz",
    log:
        "logs/study_table/{encoder}/{recon}.log",
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/study_table.py"),
        seed=SEED,
        recon_frames=config["reconstruct"]["frames"],
    script:
        "../workflow_scripts/study_table.py"


rule train:
    input:
        unpack(study_inputs),
    output:
        model=protected("results/models/{encoder}/{recon}/{method}/model.pt"),
        card="results/models/{encoder}/{recon}/{method}/model.json",
        train_log="results/models/{encoder}/{recon}/{method}/train_log.csv",
    log:
        "logs/train/{encoder}/{recon}/{method}.log",
    benchmark:
        "benchmarks/out/train/{encoder}/{recon}/{method}.tsv"
    conda:
        "../envs/realscale.yaml"
    # One torch thread: two trainings then run side by side on 2 cores (about 1.3x the throughput
    # of one on two threads), and none spins against a concurrent job. Clusters set more
    # (profiles/slurm set-threads).
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/train.py"),
        train=train_settings,
        render=config["render"],
        seed=SEED,
        recon_frames=config["reconstruct"]["frames"],
        version=versions.MODEL,
        feature_version=encoder_version,
    script:
        "../workflow_scripts/train.py"


# The model that estimates of user photos use: trained like ``train``, with ``estimate.train``'s
# settings on top (chosen for real photos, where the main job's are chosen for its test split).
use rule train as train_for_estimates with:
    output:
        model=protected(
            "results/models/{encoder}/{recon}/for_estimates/{method}/model.pt"
        ),
        card="results/models/{encoder}/{recon}/for_estimates/{method}/model.json",
        train_log="results/models/{encoder}/{recon}/for_estimates/{method}/train_log.csv",
    log:
        "logs/train/{encoder}/{recon}/for_estimates/{method}.log",
    benchmark:
        "benchmarks/out/train/{encoder}/{recon}/for_estimates/{method}.tsv"
    params:
        train=estimate_train_settings,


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
        unpack(baseline_masks),
        item_sheet="results/items.csv",
        frame_sheet="results/frames.csv",
        sidecars=baseline_sidecars,
        foods=DATASET["synthfood"]["foods_table"],
        references=DATASET["reference_objects"],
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
        summaries=lambda wildcards: cv_summary_files(),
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
