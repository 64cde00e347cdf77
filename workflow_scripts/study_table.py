"""Rule study_table: every usable item's features, V_recon and mask cues in one file."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.study import gather_study, write_study_table

log = logs.configure(snakemake.log[0], "study_table")
with logs.reported_errors(log):
    table = gather_study(
        snakemake.input.item_sheet,
        snakemake.input.frame_sheet,
        list(snakemake.input.photo_features),
        list(snakemake.input.render_features),
        list(snakemake.input.sidecars),
        list(snakemake.input.masks),
        snakemake.params.recon_frames,
        snakemake.params.seed,
    )
    write_study_table(snakemake.output.table, table)
    log.info(
        f"{len(table.photo_item)} photos of {len(set(table.photo_item))} items, "
        f"{len(table.render_item)} reconstructions, features of width {table.photo_feats.shape[1]}"
    )
