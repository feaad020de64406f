# pyetc pipeline: DEM packings -> conductance networks -> ETC, analytic models, fit, report.
# Run: snakemake --cores 2 --configfile workflows/config/demo.yaml   (see README)
from snakemake.utils import min_version

min_version("8.0")


# the demo sweep unless a --configfile was given (configs are merged, not replaced)
if not config:

    configfile: "workflows/config/demo.yaml"


include: "workflows/rules/common.smk"
include: "workflows/rules/render.smk"
include: "workflows/rules/dem.smk"
include: "workflows/rules/import.smk"
include: "workflows/rules/network.smk"
include: "workflows/rules/analytic.smk"
include: "workflows/rules/aggregate.smk"
include: "workflows/rules/fit.smk"
include: "workflows/rules/report.smk"


rule all:
    input:
        all_targets(),
    default_target: True
