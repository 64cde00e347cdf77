"""Version tags of the artifacts' producing code, put in rule params.

Bump a tag when a change alters what a stage writes (not its speed), so Snakemake
reruns exactly the jobs whose output would differ. Kept free of heavy imports:
the Snakefile reads it while building the DAG.
"""

FEATURES = {
    "efficientnet-lite0": "efficientnet-lite0/v1",
    "clip-vit-l-14-336": "clip-vit-l-14-336/v1",
    "clip-vit-b-32": "clip-vit-b-32/v1",
    "dinov2-vits14": "dinov2-vits14/v1",
}
RENDER = "rig/v1"
RECONSTRUCT = "recon/v1"
SYNTHFOOD = "synthfood/v1"
MODEL = "scale-mlp/v1"


def feature_version(encoder: str) -> str:
    """The feature version of ``encoder``; unknown encoders fall back to their name."""
    return FEATURES.get(encoder, f"{encoder}/v1")
