# Stage 8: report figures (also kept as files under OUT/figures), wrapped in report().



rule figures:
    input:
        table=os.path.join(OUT, "table.csv"),
        fit=os.path.join(OUT, "fit.json"),
        convergence=[os.path.join(OUT, "runs", PACKING_OF[s.id], "convergence.json")
                     for s in convergence_samples()],
        temperature=[os.path.join(FIG, f"temperature_{s}.png") for s in MADE],
        rose=[os.path.join(FIG, f"rose_{s}.png") for s in MADE],
    output:
        k_F=report(os.path.join(FIG, "k_vs_F.png"), caption="../report/k_vs_F.rst",
                   category="1 ETC", labels={"figure": "k against F", **ALL_LABELS}),
        k_V=report(os.path.join(FIG, "k_vs_V.png"), caption="../report/k_vs_V.rst",
                   category="1 ETC", labels={"figure": "k against V", **ALL_LABELS}),
        chf=report(os.path.join(FIG, "characteristic_fraction.csv"),
                   caption="../report/characteristic_fraction.rst", category="1 ETC",
                   labels={"figure": "characteristic fraction", **ALL_LABELS}),
        coord=report(os.path.join(FIG, "adiabatic_coordination.png"),
                     caption="../report/adiabatic_coordination.rst", category="3 connectivity",
                     labels={"figure": "adiabatic insulator and coordination", **ALL_LABELS}),
        perc=report(os.path.join(FIG, "percolation.png"), caption="../report/percolation.rst",
                    category="3 connectivity", labels={"figure": "percolation", **ALL_LABELS}),
        fit=report(os.path.join(FIG, "fit.png"), caption="../report/fit.rst",
                   category="4 parallel-column", labels={"figure": "fit", **ALL_LABELS}),
        models=report(os.path.join(FIG, "models.png"), caption="../report/models.rst",
                      category="4 parallel-column", labels={"figure": "models against network", **ALL_LABELS}),
        speed=report(os.path.join(FIG, "speed_error.png"), caption="../report/speed_error.rst",
                     category="5 speed against error", labels={"figure": "speed against error", **ALL_LABELS}),
        table=report(os.path.join(FIG, "table.csv"), caption="../report/table.rst",
                     category="6 table", labels={"figure": "aggregated table", **ALL_LABELS}),
    log:
        os.path.join(OUT, "logs", "figures.log"),
    params:
        variants=VARIANTS,
        adiabatic=adiabatic_variant(config) or "",
        convergence_ids=[s.id for s in convergence_samples()],
    conda:
        "../envs/pyetc.yaml"
    script:
        "../scripts/figures.py"


rule figure_sample:
    input:
        packing=run_dir("packing.h5"),
        arrays=run_dir("etc.h5"),
    output:
        temperature=report(os.path.join(FIG, "temperature_{sample}.png"),
                           caption="../report/temperature.rst", category="2 fields",
                           subcategory="temperature and profile",
                           labels=lambda wc: {**sample_labels(wc), "figure": "temperature and profile"}),
        rose=report(os.path.join(FIG, "rose_{sample}.png"), caption="../report/rose.rst",
                    category="2 fields", subcategory="isotropy",
                    labels=lambda wc: {**sample_labels(wc), "figure": "contact angles"}),
    log:
        os.path.join(OUT, "logs", "figures", "{sample}.log"),
    conda:
        "../envs/pyetc.yaml"
    script:
        "../scripts/figure_sample.py"
