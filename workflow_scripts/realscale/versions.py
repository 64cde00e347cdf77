"""Version tags of the artifacts' producing code, put in rule params.

Bump a tag when a change alters what a stage writes (not its speed), so Snakemake
reruns exactly the jobs whose output would differ. Kept free of heavy imports:
the Snakefile reads it while building the DAG.
"""

#: Preprocessing shared by every encoder (resize, crop, alpha compositing).
PREPROCESS = "1"
#: Per-encoder loading / pooling version.
ENCODERS = {
    "efficientnet-lite0": "1",
    "efficientnet-lite1": "1",
    "efficientnet-lite2": "1",
    "clip-vit-l-14-336": "1",
    "clip-vit-b-32": "1",
    "dinov2-vits14": "1",
    "deit-s": "1",
}
MODEL = "scale-mlp/v1"


def feature_version(encoder: str) -> str:
    """A tag that changes whenever ``encoder``'s features would change."""
    return f"{encoder}/v{ENCODERS.get(encoder, '1')}/pre{PREPROCESS}"
