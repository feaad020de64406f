# Stage 5: the parallel-column expression and the classic mixture models for each packing.


rule analytic:
    input:
        run_dir("packing.h5"),
    output:
        run_dir("predict.json"),
    benchmark:
        os.path.join(OUT, "benchmarks", "analytic", "{sample}.tsv")
    log:
        os.path.join(OUT, "logs", "analytic", "{sample}.log"),
    params:
        pyetc=PYETC,
        radius=config["analytic"]["radius"],
    conda:
        "../envs/pyetc.yaml"
    shell:
        "{params.pyetc} predict {input:q} --model all --radius {params.radius} -o {output:q} > {log:q} 2>&1"
