"""Rule stage_photos: one adapter item's frames as PNG photos and masks, and its meta.json."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.adapters.stage import stage_photo_item
from realscale.layout import ItemFiles

log = logs.configure(snakemake.log[0], "stage_photos")
with logs.reported_errors(log):
    stage_photo_item(
        dataset=snakemake.wildcards.dataset,
        item=dict(snakemake.params.item),
        frames=[dict(f) for f in snakemake.params.frames],
        files=ItemFiles.of(snakemake.output, mesh=snakemake.input.get("mesh", None)),
        sidecar_path=snakemake.input.get("sidecar", None),
        log=log.info,
    )
