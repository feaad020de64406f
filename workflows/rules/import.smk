# Stage 3: import the dumps into the packing file, checked against the scene; a sample
# whose scene another sample already makes uses that packing (a verbatim copy).


rule import_packing:
    # only samples that make their own packing (the others copy it: share_packing)
    wildcard_constraints:
        sample=_alternatives(MADE),
    input:
        scene=run_dir("scene.yaml"),
        dem=run_dir("dem"),
    output:
        run_dir("packing.h5"),
    benchmark:
        os.path.join(OUT, "benchmarks", "import", "{sample}.tsv")
    log:
        os.path.join(OUT, "logs", "import", "{sample}.log"),
    params:
        pyetc=PYETC,
        engine=lambda wildcards: sample(wildcards).engine,
    conda:
        "../envs/pyetc.yaml"
    shell:
        "{params.pyetc} import {params.engine} {input.dem} --scene {input.scene} -o {output} > {log} 2>&1"


rule share_packing:
    wildcard_constraints:
        sample=_alternatives(SHARED),
    input:
        source_packing,
    output:
        run_dir("packing.h5"),
    log:
        os.path.join(OUT, "logs", "import", "{sample}.log"),
    params:
        source=lambda wildcards: PACKING_OF[wildcards.sample],
    conda:
        "../envs/pyetc.yaml"
    shell:
        "(cp {input} {output}.part && mv {output}.part {output} && "
        "echo 'same scene as {params.source} (all but the name): copied its packing {input}') > {log} 2>&1"
