"""Metrics, breakdowns, ablation tables and plots: everything in results/ that a reader looks at."""


rule evaluate:
    input:
        item_sheet="results/items.csv",
        frame_sheet="results/frames.csv",
        predictions=PLAN.prediction_files(),
        view_ablation=PLAN.view_ablation_files(),
        real_scale=f"results/real_scale/{ENCODER}/{RECON}",
        excluded="results/excluded_items.csv",
    output:
        metrics=report(
            "results/metrics.csv", caption="../report/metrics.rst", category="Metrics"
        ),
        all_frames=report(
            "results/metrics_all_frames.csv",
            caption="../report/metrics_all_frames.rst",
            category="Metrics",
        ),
        per_photo=report(
            "results/metrics_per_photo.csv",
            caption="../report/metrics_per_photo.rst",
            category="Metrics",
        ),
        by_size=report(
            "results/metrics_by_size.csv",
            caption="../report/by_size.rst",
            category="Breakdowns",
        ),
        by_category=report(
            "results/metrics_by_category.csv",
            caption="../report/by_category.rst",
            category="Breakdowns",
        ),
        by_dataset_split=report(
            "results/metrics_by_dataset_split.csv",
            caption="../report/by_dataset_split.rst",
            category="Breakdowns",
        ),
        ablation_views=report(
            "results/ablation_views.csv",
            caption="../report/ablation.rst",
            category="Ablations",
        ),
        ablation_inputs=report(
            "results/ablation_inputs.csv",
            caption="../report/ablation.rst",
            category="Ablations",
        ),
        ablation_encoders=report(
            "results/ablation_encoders.csv",
            caption="../report/ablation.rst",
            category="Ablations",
        ),
        ablation_recon=report(
            "results/ablation_recon.csv",
            caption="../report/ablation.rst",
            category="Ablations",
        ),
        failed="results/failed_items.csv",
    log:
        "logs/evaluate.log",
    localrule: True
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/evaluate.py"),
        encoder=ENCODER,
        recon=RECON,
        datasets={
            "train_dataset": PLAN.train_dataset,
            "test_dataset": PLAN.test_dataset,
        },
        notes=DATASET_NOTES,
    script:
        "../workflow_scripts/evaluate.py"


rule plots:
    input:
        item_sheet="results/items.csv",
        frame_sheet="results/frames.csv",
        predictions=PLAN.prediction_files(),
        train_logs=[
            f"results/models/{e}/{r}/{m}/train_log.csv"
            for e, r, m in PLAN.method_combos()
            if r == RECON and e == ENCODER
        ],
        photos=test_photos,
        renders=test_renders,
    output:
        est_vs_gt=report(
            "results/plots/est_vs_gt.png",
            caption="../report/est_vs_gt.rst",
            category="Figures",
        ),
        size_buckets=report(
            "results/plots/size_buckets.png",
            caption="../report/size_buckets.rst",
            category="Figures",
        ),
        loss_curves=report(
            "results/plots/loss_curves.png",
            caption="../report/loss.rst",
            category="Figures",
        ),
        plate=report(
            "results/plots/error_vs_plate.png",
            caption="../report/error_vs_plate.rst",
            category="Figures",
        ),
        best_worst=report(
            "results/plots/best_worst.png",
            caption="../report/best_worst.rst",
            category="Figures",
        ),
    log:
        "logs/plots.log",
    localrule: True
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/plots.py"),
        recon=RECON,
        encoder=ENCODER,
    script:
        "../workflow_scripts/plots.py"
