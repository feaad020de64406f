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
        # pair factors f_<a>_<b> carry material names, which may hold spaces
        free=shlex.quote(",".join(config["fit"]["free"])),
        target=config["fit"]["target"],
        # the contact model behind the default c, as the analytic stage's
        contact=config["analytic"]["radius"],
        conductive=shlex.quote(config["conductive"]["material"]),
    conda:
        "../envs/pyetc.yaml"
    shell:
        # the sweep's samples only (not the convergence study's), each packing once; data
        # that cannot be fitted give a fit.json saying why, not a pipeline without figures
        "{params.pyetc} fit {input:q} --model {params.model} --free {params.free} "
        "--target {params.target} --contact {params.contact} --conductive {params.conductive} "
        "--where study=main --record-failure -o {output:q} > {log:q} 2>&1"
