"""Checkpoint item_sheets: results/items.csv and results/frames.csv, less any item that failed its checks."""

from realscale import logs
from realscale.adapters.stage import write_adapter_sheets

log = logs.configure(snakemake.log[0], "item_sheets")
with logs.reported_errors(log):
    for note in snakemake.params.notes:
        log.info(note)
    write_adapter_sheets(
        source_items=list(snakemake.params.source_items),
        meta_paths=list(snakemake.input.metas),
        check_paths=list(snakemake.input.checks),
        skipped=list(snakemake.params.skipped),
        foods_table=snakemake.input.foods,
        outputs=dict(snakemake.output.items()),
        log=log.info,
        references_table=snakemake.input.references,
        skip_invalid=snakemake.params.skip_invalid,
    )
