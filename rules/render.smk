"""Multi-view renders of each canonical mesh: the paper's rig of elevations x evenly spaced azimuths."""


rule render_views:
    input:
        mesh="results/meshes/{recon}/{item}/{frame}.ply",
    output:
        views=directory("results/renders/{recon}/{item}/{frame}"),
    log:
        "logs/render/{recon}/{item}/{frame}.log",
    conda:
        "../envs/realscale.yaml"
    threads: 1
    params:
        code=code_version_of("../workflow_scripts/render_views.py"),
        render=config["render"],
    script:
        "../workflow_scripts/render_views.py"
