"""Rule item_sheets: write results/items.csv and results/frames.csv."""

from realscale import logs
from realscale.dataset import write_synthfood_sheets

log = logs.configure(snakemake.log[0], "item_sheets")
with logs.reported_errors(log):
    write_synthfood_sheets(
        meta_paths=list(snakemake.input.metas),
        splits=snakemake.params.splits,
        categories=snakemake.params.categories,
        foods_table=snakemake.input.foods,
        items_csv=snakemake.output.item_sheet,
        frames_csv=snakemake.output.frame_sheet,
        log=log.info,
    )
