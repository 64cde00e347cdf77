"""Frozen-encoder features, cached per item; the encoder is in the path so switching never re-renders."""


rule export_encoder:
    """The frozen encoder as ONNX, once per run: the embedding jobs then start without torch."""
    output:
        "results/encoders/{encoder}.onnx",
    log:
        "logs/export_encoder/{encoder}.log",
    localrule: True
    conda:
        "../envs/realscale.yaml"
    params:
        code=code_version_of("../workflow_scripts/export_encoder.py"),
        weights=config["features"]["weights"],
        version=encoder_version,
    script:
        "../workflow_scripts/export_encoder.py"


rule embed_item:
    """Embed one item's photos and the render sets of its reconstructions (one model load).

    photos/{item}.npy holds (frames, d) rows in frame order; renders/{recon}/{item}.npy holds
    (reconstructed frames, m, d) in frame order, for the main and every extra reconstructor.

    """
    input:
        unpack(embed_inputs),
    output:
        **{
            f"renders_{recon}": ensure(
                f"results/features/{{encoder}}/renders/{recon}/{{item}}.npy",
                non_empty=True,
            )
            for recon in RECONS
        },
        photos=ensure("results/features/{encoder}/photos/{item}.npy", non_empty=True),
    log:
        "logs/features/{encoder}/{item}.log",
    cache: True
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/embed_item.py"),
        weights=config["features"]["weights"],
        batch_size=config["features"]["batch_size"],
        version=encoder_version,
        recons=RECONS,
        runtime=RUNTIME,
    script:
        "../workflow_scripts/embed_item.py"
