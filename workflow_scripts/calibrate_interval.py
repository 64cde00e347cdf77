"""Rule calibrate_interval: an estimate's interval, from held-out predictions of its method."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

import pandas as pd

from realscale import logs
from realscale.interval import fit_interval
from realscale.io import write_json

log = logs.configure(snakemake.log[0], "calibrate_interval")
with logs.reported_errors(log):
    method = snakemake.wildcards.method
    read = lambda path: pd.read_csv(path, dtype={"item_id": str, "frame_id": str})  # noqa: E731
    calibration = {"method": method, "model": fit_interval(read(snakemake.input.model)), "typical_portion": fit_interval(read(snakemake.input.typical))}
    for part in ("model", "typical_portion"):
        log.info("%s: %s", method if part == "model" else part, calibration[part])
    write_json(snakemake.output.interval, calibration)
