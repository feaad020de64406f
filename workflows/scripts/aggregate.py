"""Snakemake script: aggregate per-packing results into table.csv / table.h5."""
import sys

from pyetc.aggregate import sample_row, write_table
from pyetc.sweep import parse_sample_id

sm = snakemake  # noqa: F821  (injected by Snakemake)
with open(sm.log[0], "w") as log:
    sys.stderr = log
    samples = sm.params.samples
    variants = sm.params.variants
    stages = sm.params.stages
    nv, ns = len(variants), len(stages)
    rows = []
    for k, sid in enumerate(samples):
        rows.append(sample_row(
            parse_sample_id(sid),
            packing=sm.input.packings[k],
            etc=sm.input.etc[k],
            predict=sm.input.predict[k],
            variants={v: sm.input.variants[k * nv + a] for a, v in enumerate(variants)},
            benchmarks={st: sm.input.benchmarks[k * ns + a] for a, st in enumerate(stages)},
        ))
        log.write(f"{sid}: k_eff {rows[-1]['k_eff']:.5g}\n")
    write_table(rows, sm.output.csv, sm.output.h5)
    log.write(f"wrote {len(rows)} rows\n")
