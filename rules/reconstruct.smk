"""Single-view reconstruction: photo + mask -> closed mesh at canonical scale, with a V_recon sidecar."""


rule reconstruct:
    input:
        unpack(recon_inputs),
    output:
        mesh="results/meshes/{recon}/{item}/{frame}.ply",
        sidecar="results/meshes/{recon}/{item}/{frame}.json",
    log:
        "logs/reconstruct/{recon}/{item}/{frame}.log",
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/reconstruct.py"),
        reconstruct=RECON_BACKEND,
    script:
        "../workflow_scripts/reconstruct.py"
