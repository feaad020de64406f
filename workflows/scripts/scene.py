"""Snakemake script: write one sample's scene YAML (validated by the engine stage)."""
import yaml

sm = snakemake  # noqa: F821
with open(sm.log[0], "w") as log:
    with open(sm.output[0], "w") as out:
        yaml.safe_dump(sm.params.scene, out, sort_keys=False)
    log.write(f"wrote {sm.output[0]}\n")
