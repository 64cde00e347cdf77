"""Checkpoint item_sheets: check every item's inputs, then write results/items.csv and results/frames.csv
less any item that failed its checks."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.adapters.stage import write_adapter_sheets
from realscale.checks import checked_items

log = logs.configure(snakemake.log[0], "item_sheets")
with logs.reported_errors(log):
    for note in snakemake.params.notes:
        log.info(note)
    records = checked_items(
        [dict(item) for item in snakemake.params.item_inputs],
        record_dir=snakemake.params.check_dir,
        version=snakemake.params.code,
        log=log.info,
    )
    write_adapter_sheets(
        source_items=list(snakemake.params.source_items),
        meta_paths=list(snakemake.input.metas),
        check_records=records,
        skipped=list(snakemake.params.skipped),
        foods_table=snakemake.input.foods,
        outputs=dict(snakemake.output.items()),
        log=log.info,
        references_table=snakemake.input.references,
        skip_invalid=snakemake.params.skip_invalid,
    )
