"""Rule evaluate: results/metrics.csv and its breakdowns and ablation tables."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.evaluate import evaluate_all

log = logs.configure(snakemake.log[0], "evaluate")
with logs.reported_errors(log):
    evaluate_all(
        snakemake.input.item_sheet,
        snakemake.input.excluded,
        list(snakemake.input.predictions),
        list(snakemake.input.view_ablation),
        dict(snakemake.output.items()),
        snakemake.params.encoder,
        snakemake.params.recon,
        log=log.info,
        datasets=dict(snakemake.params.datasets),
        notes=list(snakemake.params.notes),
    )
