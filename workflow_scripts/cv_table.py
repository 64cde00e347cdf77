"""Rule cv_table: every evaluated method's CV figures on the training items, side by side."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.evaluate import cv_table
from realscale.io import read_json, write_csv

log = logs.configure(snakemake.log[0], "cv_table")
with logs.reported_errors(log):
    table = cv_table([read_json(path) for path in snakemake.input.summaries])
    write_csv(snakemake.output.table, table)
    for row in table.itertuples():
        log.info(f"{row.method}: {row.MAPE_pct_per_photo:.1f}% per photo, {row.MAPE_pct_per_item:.1f}% per item")
