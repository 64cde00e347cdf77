"""Predictions on test items, the non-learned baselines, and the real-scale meshes."""

from realscale.methods import (
    BASELINE_METHODS,
    BLEND_METHODS,
    LEARNED_METHODS,
    TWO_PHOTO_BASELINES,
)


rule predict:
    input:
        unpack(study_inputs),
        model="results/models/{encoder}/{recon}/{method}/model.pt",
    output:
        predictions="results/predictions/{encoder}/{recon}/{method}.csv",
    log:
        "logs/predict/{encoder}/{recon}/{method}.log",
    wildcard_constraints:
        method="|".join(LEARNED_METHODS),
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/predict.py"),
        split="test",
        views=config["predict"]["views"],
        render=config["render"],
        seed=SEED,
        recon_frames=config["reconstruct"]["frames"],
        feature_stats=config["predict"]["feature_stats"],
    script:
        "../workflow_scripts/predict.py"


use rule predict as predict_views with:
    output:
        predictions="results/predictions/{encoder}/{recon}/views/{method}_m{views}.csv",
    log:
        "logs/predict/{encoder}/{recon}/views/{method}_m{views}.log",
    conda:
        "../envs/realscale.yaml"
    params:
        code=rules.predict.params.code,
        split="test",
        views=view_count,
        render=config["render"],
        seed=SEED,
        recon_frames=config["reconstruct"]["frames"],
        feature_stats=config["predict"]["feature_stats"],


rule baseline:
    """The non-learned baselines: means, the typical portion, coin and plate reference-object scaling."""
    input:
        unpack(baseline_inputs),
    output:
        predictions="results/predictions/baselines/{method}.csv",
    log:
        "logs/baseline/{method}.log",
    wildcard_constraints:
        method="|".join(BASELINE_METHODS),
    localrule: True
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/baseline.py"),
        seed=SEED,
        recon_frames=config["reconstruct"]["frames"],
    script:
        "../workflow_scripts/baseline.py"


rule blend:
    """A learned method and a reference-object baseline, averaged in log space per photo."""
    input:
        learned=lambda wildcards: f"results/predictions/{wildcards.encoder}/{wildcards.recon}/{BLEND_METHODS[wildcards.method][0]}.csv",
        reference=lambda wildcards: f"results/predictions/baselines/{BLEND_METHODS[wildcards.method][1]}.csv",
    output:
        predictions="results/predictions/{encoder}/{recon}/{method}.csv",
    log:
        "logs/blend/{encoder}/{recon}/{method}.log",
    wildcard_constraints:
        method="|".join(BLEND_METHODS),
    localrule: True
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/blend.py"),
    script:
        "../workflow_scripts/blend.py"


rule coin_prior_fit:
    """coin_prior's corrections fitted on the training photos: an estimate's blend reads them."""
    input:
        item_sheet=ESTIMATE_ITEM_SHEET,
        frame_sheet="results/frames.csv",
        masks=lambda wildcards: every_mask(),
        references=DATASET["reference_objects"],
        foods=DATASET["synthfood"]["foods_table"],
    output:
        fit="results/models/reference/coin_prior.json",
    log:
        "logs/baseline/coin_prior_fit.log",
    localrule: True
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/coin_prior_fit.py"),
        seed=SEED,
        recon_frames=config["reconstruct"]["frames"],
    script:
        "../workflow_scripts/coin_prior_fit.py"


rule plate_share_fit:
    """The plate part's corrections (realscale.plate_share) fitted on the estimates' training
    photos, and each photo's part held out in the cross-validation's folds: an estimate without
    a reference object blends it (estimate.plate_share), calibrated on the held-out parts.
    """
    input:
        item_sheet=ESTIMATE_ITEM_SHEET,
        frame_sheet="results/frames.csv",
        masks=lambda wildcards: every_mask(),
        foods=DATASET["synthfood"]["foods_table"],
    output:
        fit="results/models/reference/plate_share.json",
        held_out="results/cv/plate_share/held_out.csv",
    log:
        "logs/baseline/plate_share_fit.log",
    localrule: True
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/plate_share_fit.py"),
        folds=config["cross_validate"]["folds"],
        fold_seed=config["train"]["seed"],
        seed=SEED,
        recon_frames=config["reconstruct"]["frames"],
    script:
        "../workflow_scripts/plate_share_fit.py"


rule two_photo_fit:
    """A two-photo baseline (coin_two_view's ridge, or coin_fill's factors) fitted on the
    training items with a top and a side photo, and its interval from their cross-validation:
    a two-photo estimate (<name>.side.<ext>) reads it.

    """
    input:
        item_sheet=ESTIMATE_ITEM_SHEET,
        frame_sheet="results/frames.csv",
        masks=lambda wildcards: every_mask(),
        foods=DATASET["synthfood"]["foods_table"],
        references=DATASET["reference_objects"],
    output:
        fit="results/models/reference/{method}.json",
    log:
        "logs/baseline/{method}_fit.log",
    wildcard_constraints:
        method="|".join(TWO_PHOTO_BASELINES),
    localrule: True
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/two_photo_fit.py"),
        seed=SEED,
        recon_frames=config["reconstruct"]["frames"],
        folds=config["cross_validate"]["folds"],
        fold_seed=config["train"]["seed"],
    script:
        "../workflow_scripts/two_photo_fit.py"


rule real_scale_meshes:
    """Every test item's headline reconstruction scaled by cbrt(v_hat) into metres (pairwise model),
    {item}.glb each, in one job: the work per mesh is far below a process start-up."""
    input:
        predictions="results/predictions/{encoder}/{recon}/pairwise.csv",
        meshes=primary_meshes,
    output:
        meshes=directory("results/real_scale/{encoder}/{recon}"),
    log:
        "logs/real_scale/{encoder}/{recon}.log",
    localrule: True
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/real_scale_mesh.py"),
    script:
        "../workflow_scripts/real_scale_mesh.py"
