"""realscale: real-scale single-image 3D reconstruction for food portion estimation.

A pure library (no Snakemake imports): every stage of the workflow calls one
function from here, so each piece can be tested directly with pytest.
"""

__version__ = "0.1.0"
