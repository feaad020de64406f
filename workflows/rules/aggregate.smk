# Stage 6: one tidy table (CSV + HDF5), one row per packing.



rule aggregate:
    input:
        packings=sample_files("packing.h5"),
        etc=sample_files("etc.json"),
        predict=sample_files("predict.json"),
        variants=[f for s in zip(*(sample_files(f"etc_{v}.json") for v in VARIANTS)) for f in s],
        benchmarks=[f for s in zip(*(sample_benchmarks(st) for st in ("dem", "import", "network", "analytic")))
                    for f in s],
    output:
        csv=os.path.join(OUT, "table.csv"),
        h5=os.path.join(OUT, "table.h5"),
    log:
        os.path.join(OUT, "logs", "aggregate.log"),
    params:
        samples=sample_records(),
        packing_of=[PACKING_OF[s] for s in SAMPLES],
        variants=VARIANTS,
        stages=["dem", "import", "network", "analytic"],
    conda:
        "../envs/pyetc.yaml"
    script:
        "../scripts/aggregate.py"
