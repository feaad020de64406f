# Python side of the pipeline for `snakemake --software-deployment-method conda`.
# The default route (README, `make demo`) installs the same packages into .venv instead.
# Run it from the repository root: Snakemake copies this file to .snakemake/conda/,
# and conda resolves the pip path below from that copy (../.. = the working directory).
# Under --sdm conda the rules call the env's `python -m pyetc.cli`. Not tested here
# (no conda on the development machines).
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
