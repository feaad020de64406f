# Stage 4: conductance network, solve, k_eff (main law and variants, e.g. adiabatic rubber).


rule network:
    input:
        run_dir("packing.h5"),
    output:
        json=run_dir("etc.json"),
        arrays=run_dir("etc.h5"),
    benchmark:
        os.path.join(OUT, "benchmarks", "network", "{sample}.tsv")
    log:
        os.path.join(OUT, "logs", "network", "{sample}.log"),
    params:
        pyetc=PYETC,
        args=network_args(),
    conda:
        "../envs/pyetc.yaml"
    shell:
        "{params.pyetc} etc {input:q} {params.args} -o {output.json:q} > {log:q} 2>&1"


rule network_variant:
    input:
        run_dir("packing.h5"),
    output:
        json=run_dir("etc_{variant}.json"),
        arrays=run_dir("etc_{variant}.h5"),
    log:
        os.path.join(OUT, "logs", "network", "{sample}_{variant}.log"),
    params:
        pyetc=PYETC,
        args=lambda wildcards: network_args(wildcards.variant),
    wildcard_constraints:
        variant="|".join(map(re.escape, VARIANTS)) if VARIANTS else "no_variants",
    conda:
        "../envs/pyetc.yaml"
    shell:
        "{params.pyetc} etc {input:q} {params.args} -o {output.json:q} > {log:q} 2>&1"


rule convergence:
    input:
        run_dir("packing.h5"),
    output:
        run_dir("convergence.json"),
    log:
        os.path.join(OUT, "logs", "convergence", "{sample}.log"),
    params:
        pyetc=PYETC,
        solvers=",".join(config.get("convergence", {}).get("solvers", [])),
        rtols=",".join(str(r) for r in config.get("convergence", {}).get("rtols", [])),
        args=network_args(solve=False),
    conda:
        "../envs/pyetc.yaml"
    shell:
        "{params.pyetc} convergence {input:q} --solvers {params.solvers} --rtols {params.rtols} "
        "{params.args} -o {output:q} > {log:q} 2>&1"
