"""Rule cross_validate_blend: a blend's CV predictions from its two parts' CV predictions."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

import pandas as pd

from realscale import logs
from realscale.blend import blend_cv, with_plate_part
from realscale.evaluate import cv_summary
from realscale.io import write_csv, write_json

log = logs.configure(snakemake.log[0], "cross_validate_blend")
with logs.reported_errors(log):
    method = snakemake.wildcards.method
    parts = [pd.read_csv(path, dtype={"item_id": str, "frame_id": str}) for path in (snakemake.input.learned, snakemake.input.reference)]
    predictions = blend_cv(method, *parts)
    if snakemake.input.get("plate"):  # the estimates' plate part, where no reference object scaled the photo
        predictions = with_plate_part(predictions, pd.read_csv(snakemake.input.plate[0], dtype={"item_id": str, "frame_id": str}))
        log.info(f"{method}: {int(predictions.plate_blended.sum())} held-out photos without a reference object blended with the plate part")
    summary = cv_summary(predictions, method, {}, snakemake.params.folds)
    log.info(
        f"{method}: {int(predictions.blended.sum())} of {len(predictions)} held-out photos blended; MAPE "
        f"{summary['per_photo']['MAPE_pct']:.1f}% per photo, {summary['per_item']['MAPE_pct']:.1f}% per item"
    )
    write_csv(snakemake.output.predictions, predictions)
    write_json(snakemake.output.summary, summary)
