"""Rule estimate_item_sheet: the item sheet with every item a training item, for what estimates fit on."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

import pandas as pd

from realscale import logs
from realscale.dataset import every_item_trains
from realscale.io import write_csv

log = logs.configure(snakemake.log[0], "estimate_item_sheet")
with logs.reported_errors(log):
    items = pd.read_csv(snakemake.input.item_sheet, dtype=str, keep_default_na=False)  # cells as written
    write_csv(snakemake.output.item_sheet, every_item_trains(items))
    held = int((items.split == "test").sum())
    log.info(f"{len(items)} items, every one a training item of the estimates ({held} from the main job's test split)")
