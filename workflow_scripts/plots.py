"""Rule plots: the report's figures."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from pathlib import Path

from realscale import logs
from realscale.plots import make_plots

log = logs.configure(snakemake.log[0], "plots")
with logs.reported_errors(log):
    make_plots(
        snakemake.input.frame_sheet,
        list(snakemake.input.predictions),
        list(snakemake.input.train_logs),
        photo_paths={Path(p).parent.parent.name: p for p in snakemake.input.photos},
        contact_paths={Path(p).parent.name: str(Path(p) / "contact.png") for p in snakemake.input.renders},
        outputs=dict(snakemake.output.items()),
        main_encoder=snakemake.params.encoder,
        main_recon=snakemake.params.recon,
    )
