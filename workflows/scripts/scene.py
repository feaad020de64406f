"""Snakemake script: write one sample's scene YAML (validated by the engine stage)."""
import sys
import traceback

import yaml

from pyetc.atomic import atomic_write
from pyetc.sweep import samples, scene_dict

sm = snakemake  # noqa: F821
with open(sm.log[0], "w") as log:
    try:
        # the whole scene, timeout included (the rule's param, what Snakemake tracks,
        # leaves the timeout out)
        scene = scene_dict(sm.config, {s.id: s for s in samples(sm.config)}[sm.wildcards.sample])
        with atomic_write(sm.output[0]) as tmp:
            with open(tmp, "w") as out:
                yaml.safe_dump(scene, out, sort_keys=False)
        log.write(f"wrote {sm.output[0]}\n")
    except Exception:
        traceback.print_exc(file=log)
        sys.exit(1)
