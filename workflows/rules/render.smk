# Stage 1: one scene file and one rendered deck (pyetc's Jinja renderer) per sample.


rule scene:
    output:
        run_dir("scene.yaml"),
    log:
        os.path.join(OUT, "logs", "scene", "{sample}.log"),
    conda:
        "../envs/pyetc.yaml"
    # tracked by Snakemake: the scene without its timeout, numbers and keys canonical
    # (sweep.scene_fingerprint); the script writes the whole scene
    params:
        scene=lambda wildcards: scene_fingerprint(config, sample(wildcards)),
    script:
        "../scripts/scene.py"


rule render:
    input:
        run_dir("scene.yaml"),
    output:
        directory(run_dir("deck")),
    log:
        os.path.join(OUT, "logs", "render", "{sample}.log"),
    # tracked too: the resolved scene (defaults, presets) and the driver's deck settings
    # (sweep.deck_inputs), which a newer pyetc may change without the scene or template
    params:
        pyetc=PYETC,
        template_hash=lambda wildcards: TEMPLATE_HASHES[sample(wildcards).engine],
        deck_inputs=lambda wildcards: DECK_INPUTS[wildcards.sample],
    conda:
        "../envs/pyetc.yaml"
    shell:
        "{params.pyetc} render {input:q} -o {output:q} > {log:q} 2>&1"
