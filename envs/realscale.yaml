# Conda environment for --software-deployment-method conda: the same pinned pip
# requirements as the quick start's venv (environment.txt).
channels:
  - conda-forge
dependencies:
  - python=3.11
  - pip
  - pip:
      - -r ../environment.txt
