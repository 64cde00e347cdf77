"""Shared by the train and predict rule scripts: the study tables from the rule's inputs."""

from realscale.pipeline import load_study


def study_from_rule(smk, method: str):
    """:func:`realscale.pipeline.load_study` on the inputs of a train/predict job."""
    return load_study(
        smk.input.item_sheet,
        smk.input.frame_sheet,
        list(smk.input.photo_features),
        list(smk.input.render_features),
        list(smk.input.sidecars),
        list(smk.input.get("masks", [])),
        smk.params.recon_frames,
        smk.params.seed,
        method,
        split=smk.params.get("split"),
    )
