# `make run`: create .venv if missing, install rotdisp, run the default Snakemake sweep.
# `make test`: same environment plus the test extra, run the whole suite.
PYTHON ?= python3
VENV   ?= .venv
BIN     = $(VENV)/bin
STAMP   = $(VENV)/.installed
JOBS   ?= 2

.PHONY: run test test-slurm bench clean

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e '.[test]'
	touch $@

run: $(STAMP)
	PATH="$(abspath $(BIN)):$$PATH" $(BIN)/snakemake -j$(JOBS)

test: $(STAMP)
	PATH="$(abspath $(BIN)):$$PATH" $(BIN)/python -m pytest

# the sweep through a real one-node SLURM on this machine (root; Debian's packages), not part of
# `test`: scripts/test_slurm.sh installs the slurm extra, starts and stops the cluster
test-slurm: $(STAMP)
	VENV=$(VENV) bash scripts/test_slurm.sh

bench: $(STAMP)
	$(BIN)/python benchmarks/mc_throughput.py

clean:
	rm -rf results .snakemake
