# Two commands do all the set-up on a fresh machine (see README.md):
#   make demo   - virtual environment, install, `nanoctl reproduce` -> results/report.md
#   make test   - test dependencies and the whole test suite
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin

.PHONY: demo test bench venv clean

$(BIN)/python:
	@echo "[make] creating the virtual environment $(VENV) ..."
	$(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

venv: $(BIN)/python
	@echo "[make] installing nanoctl and its dependencies into $(VENV) (numpy, scipy, numba, matplotlib, ...;" \
	      "a few minutes the first time, seconds after) ..."
	$(BIN)/python -m pip install --quiet --progress-bar off -e ".[test]"

demo: venv
	@echo "[make] running every experiment (see README: about 20 min on 2 cores, the first run also compiles" \
	      "the numerical kernels) -> results/report.md and results/report.html ..."
	OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 $(BIN)/nanoctl reproduce --out results

test: venv
	@echo "[make] running the test suite (about 7 min on 2 cores) ..."
	OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 $(BIN)/python -m pytest -q

bench: venv
	OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 $(BIN)/python -m pytest benchmarks --benchmark-enable -q

clean:
	rm -rf $(VENV) results .pytest_cache
