# SLURM profile (snakemake-executor-plugin-slurm).  Use:
#   snakemake --profile workflows/profiles/slurm --configfile workflows/config/lee2015.yaml
# Rules declare threads, mem_mb and runtime; the DEM rule also declares mpi_tasks, so set
# mpi_ranks in the sweep config to run LIGGGHTS on several MPI ranks per job.
executor: slurm
jobs: 100
keep-going: true
rerun-incomplete: true
latency-wait: 60
default-resources:
  slurm_partition: "compute"
  mem_mb: 2000
  runtime: 60
set-resources:
  dem:
    tasks: 1
    cpus_per_task: 1
  network:
    mem_mb: 8000
