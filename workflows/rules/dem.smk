# Stage 2: run the DEM engine on the rendered deck (LIGGGHTS under MPI with threads > 1).


rule dem:
    input:
        scene=run_dir("scene.yaml"),
        deck=run_dir("deck"),
    output:
        directory(run_dir("dem")),
    benchmark:
        os.path.join(OUT, "benchmarks", "dem", "{sample}.tsv")
    log:
        engine=os.path.join(OUT, "logs", "dem", "{sample}.engine.log"),
        pyetc=os.path.join(OUT, "logs", "dem", "{sample}.log"),
    # pyetc itself from the conda env; the engines from Debian packages or site modules
    conda:
        "../envs/pyetc.yaml"
    envmodules:
        "liggghts",
        "yade",
        "openmpi",
    threads: lambda wildcards: dem_threads(wildcards)
    # on SLURM (executor plugin) a LIGGGHTS job with several ranks is an MPI job:
    # ntasks = ranks, and mpirun runs inside the allocation; other jobs take one task
    resources:
        mem_mb=2000,
        runtime=lambda wildcards: dem_runtime(wildcards),
        tasks=lambda wildcards: dem_threads(wildcards),
        cpus_per_task=1,
        mpi=lambda wildcards: "mpirun" if dem_threads(wildcards) > 1 else "",
        engine_timeout_s=lambda wildcards: dem_timeout(wildcards),
    params:
        pyetc=PYETC,
    shell:
        "rm -rf {output:q} && cp -r {input.deck:q} {output:q} && "
        "{params.pyetc} run {input.scene:q} {output:q} --np {threads} "
        "--timeout {resources.engine_timeout_s} --log {log.engine:q} > {log.pyetc:q} 2>&1"
