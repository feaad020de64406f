# pyetc: the two commands a new user needs are `make demo` and `make test`.
# Both install what they need (Debian packages, a virtual environment) and are
# safe to run twice: each step checks whether its work is already done.

SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
PIP := $(VENV)/bin/pip
DEB_PACKAGES := liggghts yade openmpi-bin python3-numpy python3-venv
CORES ?= 2
CONFIG ?= workflows/config/demo.yaml
OUT ?= results/demo

.PHONY: setup system venv test test-fast demo report lint bench docs clean

setup: system venv

# Debian packages: installed only when one is missing (apt-get needs root or sudo)
system:
	@missing=""; for p in $(DEB_PACKAGES); do dpkg -s $$p >/dev/null 2>&1 || missing="$$missing $$p"; done; \
	if [ -n "$$missing" ]; then \
	  echo "installing Debian packages:$$missing"; \
	  SUDO=""; [ "$$(id -u)" -ne 0 ] && SUDO=sudo; \
	  $$SUDO apt-get update -qq && DEBIAN_FRONTEND=noninteractive $$SUDO apt-get install -y -qq $$missing; \
	else echo "Debian packages present: $(DEB_PACKAGES)"; fi

# the project's virtual environment; reinstalled only when pyproject.toml changed
venv: $(VENV)/.installed

$(VENV)/.installed: pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PIP) install -q --upgrade pip
	$(PIP) install -q -e '.[test,workflow,fem]'
	@touch $@

# the whole suite: unit tests, real LIGGGHTS and YADE runs, the pipeline end to end
test: setup
	CI=$${CI:-} $(VENV)/bin/pytest -q -ra

# without the engines and the pipeline (under a minute)
test-fast: venv
	$(VENV)/bin/pytest -q -m "not engine and not workflow"

# the demo sweep to an HTML report ($(OUT)/report.html)
demo: setup
	$(VENV)/bin/snakemake --cores $(CORES) --configfile $(CONFIG) --config out=$(OUT) \
	  --rerun-incomplete --printshellcmds
	$(VENV)/bin/snakemake --cores 1 --configfile $(CONFIG) --config out=$(OUT) \
	  --report $(OUT)/report.html
	@echo "report: $(OUT)/report.html"

# the command reference, from the parsers themselves
docs: venv
	$(PY) -c "from pyetc.cli import reference_markdown; open('docs/cli.md', 'w').write(reference_markdown())"

lint: venv
	$(VENV)/bin/snakemake --lint --configfile $(CONFIG)

bench: setup
	$(PY) benchmarks/bench_network.py

clean:
	rm -rf results .snakemake .pytest_cache
