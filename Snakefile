# pyetc pipeline: DEM packings -> conductance networks -> ETC, analytic models, fit, report.
# Run: snakemake --cores 2 --configfile workflows/config/demo.yaml   (see README)
from snakemake.utils import min_version

min_version("8.0")


import os

# the demo sweep unless a --configfile was given (config files are merged, not
# replaced, so the demo's cases must not leak into another sweep); --config KEY=VALUE
# alone still runs the demo with that change. Found beside this Snakefile, so that
# --directory may point anywhere.
if not getattr(workflow, "overwrite_configfiles", None) and not config.get("cases"):

    configfile: os.path.join(workflow.basedir, "workflows", "config", "demo.yaml")


include: "workflows/rules/common.smk"
include: "workflows/rules/render.smk"
include: "workflows/rules/dem.smk"
include: "workflows/rules/import.smk"
include: "workflows/rules/network.smk"
include: "workflows/rules/analytic.smk"
include: "workflows/rules/aggregate.smk"
include: "workflows/rules/fit.smk"
include: "workflows/rules/report.smk"


# bookkeeping jobs run on the submit host, not as cluster jobs of their own
localrules:
    all,
    scene,
    aggregate,
    fit,


rule all:
    input:
        all_targets(),
    default_target: True
