# Stage 3: import the dumps into the packing file, checked against the scene.


rule import_packing:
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
        "{params.pyetc} import {params.engine} {input.dem:q} --scene {input.scene:q} -o {output:q} > {log:q} 2>&1"
