"""Snakemake script: aggregate per-packing results into table.csv / table.h5."""
import sys
import traceback

from pyetc.aggregate import sample_row, write_table
from pyetc.sweep import Sample

sm = snakemake  # noqa: F821  (injected by Snakemake)
with open(sm.log[0], "w") as log:
    try:
        variants = sm.params.variants
        stages = sm.params.stages
        nv, ns = len(variants), len(stages)
        rows = []
        for k, fields in enumerate(sm.params.samples):
            s = Sample(**fields)
            rows.append(sample_row(
                s,
                packing_id=sm.params.packing_of[k],
                packing=sm.input.packings[k],
                etc=sm.input.etc[k],
                predict=sm.input.predict[k],
                variants={v: sm.input.variants[k * nv + a] for a, v in enumerate(variants)},
                benchmarks={st: sm.input.benchmarks[k * ns + a] for a, st in enumerate(stages)},
            ))
            log.write(f"{s.id}: k_eff {rows[-1]['k_eff']:.5g}\n")
        write_table(rows, sm.output.csv, sm.output.h5)
        log.write(f"wrote {len(rows)} rows\n")
    except Exception:
        # the traceback goes to the rule's log (sys.stderr would be closed with it)
        traceback.print_exc(file=log)
        sys.exit(1)
