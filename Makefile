# `make run`: create .venv if missing, install rotdisp with the workflow extra, run the default Snakemake sweep.
# `make test`: the same environment plus everything the checks need (the `dev` extra): lint, the
#              documentation built with warnings as errors, the whole test suite.
# `make docs`: the documentation site into docs/_build/html (open docs/_build/html/index.html).
# Each stamp is remade (pip reinstalls) when pyproject.toml changes.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.installed
RUN_STAMP = $(VENV)/.installed-run
JOBS   ?= 2
DOCS_BUILD = docs/_build

.PHONY: run test lint docs test-slurm bench clean

$(VENV)/bin/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# everything: the package, the workflow, the tests, the docs and the linter
$(STAMP): pyproject.toml | $(VENV)/bin/python
	$(BIN)/python -m pip install --quiet -e '.[dev]'
	touch $@ $(RUN_STAMP)

# what `make run` needs: the package and Snakemake
$(RUN_STAMP): pyproject.toml | $(VENV)/bin/python
	$(BIN)/python -m pip install --quiet -e '.[workflow]'
	touch $@

run: $(RUN_STAMP)
	PATH="$(abspath $(BIN)):$$PATH" $(BIN)/snakemake -j$(JOBS)

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

# -W --keep-going: every warning (a broken cross-reference, a public function without a docstring,
# docs/conf.py) fails the build, all of them reported; -E: no stale pages from an earlier build
docs: $(STAMP)
	$(BIN)/python -m sphinx -W --keep-going -E -q -b html docs $(DOCS_BUILD)/html

test: $(STAMP) lint docs
	PATH="$(abspath $(BIN)):$$PATH" $(BIN)/python -m pytest

# the sweep through a real one-node SLURM on this machine (root; Debian's packages), not part of
# `test`: scripts/test_slurm.sh installs the slurm extra, starts and stops the cluster
test-slurm: $(STAMP)
	VENV=$(VENV) bash scripts/test_slurm.sh

bench: $(STAMP)
	$(BIN)/python benchmarks/mc_throughput.py

clean:
	rm -rf results .snakemake $(DOCS_BUILD)
