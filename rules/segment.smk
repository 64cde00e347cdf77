"""Segmentation: photo -> food mask, for every frame of an item in one job."""


rule segment_item:
    input:
        photos=item_photos,
        provided=dataset_masks,
        meta=lambda wildcards: f"{item_dir(wildcards.item)}/meta.json",
    output:
        masks=expand("results/masks/{{segment}}/{{item}}/{frame}.png", frame=FRAMES),
    log:
        "logs/segment/{segment}/{item}.log",
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/segment_item.py"),
        frames=FRAMES,
        sam_checkpoint=config["segment"]["sam_checkpoint"],
    script:
        "../workflow_scripts/segment_item.py"
