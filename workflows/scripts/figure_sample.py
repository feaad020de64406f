"""Snakemake script: temperature field, conductivity profile and rose diagram of one packing."""
import sys
import traceback

from pyetc import plotting
from pyetc.packing import read_packing

sm = snakemake  # noqa: F821
with open(sm.log[0], "w") as log:
    try:
        p = read_packing(sm.input.packing)
        title = f"{sm.wildcards.sample}: R_D {p.attrs.get('size_ratio', float('nan')):.3g}, " \
                f"F {p.attrs.get('conductive_fraction', float('nan')):.2f}, seed {p.attrs.get('seed')}"
        plotting.temperature_profile(p, sm.input.arrays, sm.output.temperature, title=title)
        plotting.rose_panel(p, sm.output.rose, title=title)
        log.write("done\n")
    except Exception:
        traceback.print_exc(file=log)
        sys.exit(1)
