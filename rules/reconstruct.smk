"""Single-view reconstruction: photo + mask -> closed mesh at canonical scale, with a V_recon sidecar."""


rule reconstruct:
    input:
        unpack(recon_inputs),
        lib=lib("mesh", "segment", "reconstruct"),
    output:
        mesh="results/meshes/{recon}/{item}/{frame}.ply",
        sidecar="results/meshes/{recon}/{item}/{frame}.json",
    log:
        "logs/reconstruct/{recon}/{item}/{frame}.log",
    benchmark:
        "benchmarks/out/reconstruct/{recon}/{item}/{frame}.tsv"
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        command=config["reconstruct"]["command"],
        mesh_glob=config["reconstruct"]["mesh_glob"],
        timeout_s=config["reconstruct"]["timeout_s"],
        command_cwd=config["reconstruct"]["command_cwd"],
        external_root=config["reconstruct"]["external_root"],
        external_ext=config["reconstruct"]["external_ext"],
    script:
        "../workflow_scripts/reconstruct.py"
