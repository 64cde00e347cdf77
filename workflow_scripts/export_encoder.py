"""Rule export_encoder: the frozen encoder as ONNX, for embedding jobs that run without torch."""

from realscale.worker import hand_over

hand_over(snakemake)  # into the run's warm worker, if it has one, before the heavy imports

from realscale import logs
from realscale.encoders import export_onnx, load_encoder

log = logs.configure(snakemake.log[0], "export_encoder")
with logs.reported_errors(log):
    encoder = snakemake.wildcards.encoder
    model, preprocess, dim = load_encoder(encoder, device="cpu", weights=snakemake.params.weights or None)
    export_onnx(model, preprocess, snakemake.output[0], snakemake.params.version)
    log.info("exported %s (%d-d features, %s) to %s", encoder, dim, snakemake.params.version, snakemake.output[0])
