# Stage 7: fit the parallel-column expression's free parameters to the network ETCs.


rule fit:
    input:
        os.path.join(OUT, "table.csv"),
    output:
        os.path.join(OUT, "fit.json"),
    log:
        os.path.join(OUT, "logs", "fit.log"),
    params:
        pyetc=PYETC,
        model=config["fit"]["model"],
        free=",".join(config["fit"]["free"]),
        target=config["fit"]["target"],
    conda:
        "../envs/pyetc.yaml"
    shell:
        "{params.pyetc} fit {input} --model {params.model} --free {params.free} "
        "--target {params.target} -o {output} > {log} 2>&1"
