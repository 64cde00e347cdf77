"""Rule synthfood_item: generate one procedural food and photograph its frames."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.layout import ItemFiles
from realscale.synthfood.generate import PhotoShoot, generate_item

log = logs.configure(snakemake.log[0], "synthfood_item")
with logs.reported_errors(log):
    generate_item(
        item_id=snakemake.wildcards.item,
        category=snakemake.params.category,
        foods_table=snakemake.input.foods,
        seed=snakemake.params.seed,
        shoot=PhotoShoot(
            snakemake.params.frames, dict(snakemake.params.photo), snakemake.threads, snakemake.input.references
        ),
        files=ItemFiles.of(snakemake.output, mesh=snakemake.output.mesh),
        log=log.info,
    )
