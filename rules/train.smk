"""The Real-Scale Module: an MLP over [f(x), f(r_i)] -> volume scale factor v = V_gt / V_recon."""

from realscale import versions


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
    input:
        unpack(estimate_study_inputs),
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
