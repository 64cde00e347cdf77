"""Rule check_item: record every problem with one item's photos, given masks and ground-truth mesh."""

from realscale import logs
from realscale.checks import check_item
from realscale.io import write_json

log = logs.configure(snakemake.log[0], "check_item")
with logs.reported_errors(log):
    record = check_item(
        snakemake.wildcards.item,
        snakemake.params.frames,
        list(snakemake.input.photos),
        list(snakemake.input.masks),
        snakemake.input.get("gt_mesh"),
    )
    for problem in record["problems"]:
        log.error("item %r frame %r: %s", record["item_id"], problem["frame_id"], problem["message"])
    log.info("%s: %s", record["item_id"], "inputs ok" if record["ok"] else f"{len(record['problems'])} problem(s)")
    write_json(snakemake.output.check, record)
