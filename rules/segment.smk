"""Segmentation: photo -> food mask, for every frame of an item in one job."""


rule segment_item:
    input:
        photos=item_photos,
        provided=dataset_masks,
        lib=lib("segment", "pipeline"),
    output:
        masks=expand("results/masks/{{segment}}/{{item}}/{frame}.png", frame=FRAMES),
    params:
        frames=FRAMES,
        sam_checkpoint=config["segment"]["sam_checkpoint"],
    log:
        "logs/segment/{segment}/{item}.log",
    threads: 1
    script:
        "../workflow_scripts/segment_item.py"
