# SLURM profile (snakemake-executor-plugin-slurm).  Use:
#   snakemake --profile workflows/profiles/slurm --configfile workflows/config/lee2015.yaml
# Rules declare threads, mem_mb and runtime; the DEM rule also declares tasks and mpi, so
# a LIGGGHTS job with mpi_ranks > 1 (sweep config) is submitted with that many tasks and
# runs mpirun inside its allocation.
executor: slurm
jobs: 100
keep-going: true
rerun-incomplete: true
latency-wait: 60
default-resources:
  slurm_partition: "compute"
  mem_mb: 2000
  runtime: 60
# the network solves hold the Laplacian and its factorisation (N 10000 in the
# convergence study): the same memory for every rule that builds one
set-resources:
  network:
    mem_mb: 8000
  network_variant:
    mem_mb: 8000
  convergence:
    mem_mb: 8000
