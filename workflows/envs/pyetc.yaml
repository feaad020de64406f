# Python side of the pipeline for `snakemake --software-deployment-method conda`.
# The default route (README, `make demo`) installs the same packages into .venv instead.
# The DEM engines come from Debian packages (liggghts, yade, openmpi-bin) or, on a
# cluster, from environment modules (see the `dem` rule and README "Cluster use").
channels:
  - conda-forge
dependencies:
  - python=3.11
  - numpy>=1.24
  - scipy>=1.10
  - h5py>=3.8
  - networkx>=3.0
  - jinja2>=3.1
  - pyyaml>=6.0
  - jsonschema>=4.17
  - pyamg>=5.0
  - threadpoolctl>=3.1
  - tqdm>=4.60
  - matplotlib>=3.7
  - pandas>=2.0
  - pip
  - pip:
      - -e ../..
