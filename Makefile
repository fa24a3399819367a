# make report: create .venv if missing, install quadadrc with its test extras, write the report.
# make test:   same set-up, then the test suite.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= out/report
STAMP  := $(VENV)/.installed

.PHONY: report test bench install clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip setuptools wheel

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

report: $(STAMP)
	$(BIN)/quadadrc report --out $(OUT)

test: $(STAMP)
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	mkdir -p out
	$(BIN)/python -m pip install --quiet -e ".[test,bench]"
	OPENBLAS_NUM_THREADS=1 $(BIN)/python benchmarks/compiled.py --json out/bench_compiled.json
	$(BIN)/python benchmarks/codegen_step.py
	$(BIN)/python benchmarks/peers.py --json out/bench_peers.json
	$(BIN)/python benchmarks/user_calls.py --json out/bench_user_calls.json

clean:
	rm -rf $(VENV) out build *.egg-info .pytest_cache
