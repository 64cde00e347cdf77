"""Frozen-encoder features, cached per image; the encoder is in the path so switching never re-renders."""


rule embed_photos:
    """Embed every frame's photo of one item (one model load per item); rows in frame order."""
    input:
        photos=item_photos,
    output:
        features=ensure("results/features/{encoder}/photos/{item}.npy", non_empty=True),
    log:
        "logs/features/{encoder}/photos/{item}.log",
    cache: True
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/embed_photos.py"),
        weights=config["features"]["weights"],
        batch_size=config["features"]["batch_size"],
        version=encoder_version,
    script:
        "../workflow_scripts/embed_photos.py"


rule embed_renders:
    """Embed the m views of one mesh, in views.json order -> (m, d)."""
    input:
        views="results/renders/{recon}/{item}/{frame}",
    output:
        features=ensure(
            "results/features/{encoder}/renders/{recon}/{item}/{frame}.npy",
            non_empty=True,
        ),
    log:
        "logs/features/{encoder}/renders/{recon}/{item}/{frame}.log",
    cache: True
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/embed_renders.py"),
        weights=config["features"]["weights"],
        batch_size=config["features"]["batch_size"],
        version=encoder_version,
    script:
        "../workflow_scripts/embed_renders.py"
