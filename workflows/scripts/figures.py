"""Snakemake script: the sweep-level report figures from the aggregated table."""
import csv
import shutil
import sys
import traceback

from pyetc import plotting
from pyetc.aggregate import read_table
from pyetc.atomic import atomic_write

sm = snakemake  # noqa: F821


def main(log):
    rows = read_table(sm.input.table)
    conv_ids = set(sm.params.convergence_ids)
    # the main sweep: the convergence study's extra samples are left out (table column study)
    main = [r for r in rows if r.get("study", "main") == "main"]
    # the legends name a case by its cases.<name>.label where the config gives one
    labels = plotting.case_labels(sm.config)
    chf = plotting.k_vs_fraction(main, sm.output.k_F, title="network ETC against F (Lee et al. Figs. 4-5)",
                                 labels=labels)
    plotting.k_vs_fraction(main, sm.output.k_V, xkey="V", xlabel="conductive volume fraction V = (1-n) F",
                           title="network ETC against V", labels=labels)
    with atomic_write(sm.output.chf) as tmp, open(tmp, "w", newline="") as fh:
        w = csv.DictWriter(fh, fieldnames=["case", "engine", "characteristic_fraction"])
        w.writeheader()
        w.writerows(chf)
    # the variant that makes the insulator adiabatic, found by what it does
    # (sweep.adiabatic_variant): the first variant was plotted under this title before
    variant = sm.params.adiabatic or None
    plotting.coordination_panel(main, sm.output.coord, variant=variant,
                                conductive=sm.config["conductive"]["material"], labels=labels)
    # the conducting phase alone: that variant, or an electrical main network (its
    # insulator conducts no current); otherwise the panel says it has no such network
    if variant:
        kkey = f"k_eff_{variant}"
    elif sm.config["network"]["law"] == "electrical":
        kkey = "k_eff"
    else:
        kkey = None
    plotting.percolation_panel(main, sm.output.perc, kkey=kkey, labels=labels)
    plotting.fit_panel(sm.input.fit, sm.output.fit)
    # the network the fit compares with the expression (fit.target, which the config
    # check requires to be a table column), not a variant picked by its name "solid"
    plotting.models_panel(main, sm.output.models, ykey=sm.config["fit"].get("target", "k_eff"),
                          labels=labels)
    conv_rows = [r for r in rows if r["sample"] in conv_ids]
    plotting.speed_error_panel(list(sm.input.convergence), conv_rows, sm.output.speed)
    with atomic_write(sm.output.table) as tmp:
        shutil.copyfile(sm.input.table, tmp)
    log.write("done\n")


with open(sm.log[0], "w") as log:
    try:
        main(log)
    except Exception:
        traceback.print_exc(file=log)
        sys.exit(1)
