# make report: create .venv if missing, install quadadrc with its test extras, write the report.
# make test:   same set-up, then the test suite (under 6 minutes on 2 cores).
# make test-fast: the library's tests without subprocesses (-m "not cli") and long studies
#              (-m "not slow"): under a minute on 2 cores, for the edit-test loop.
# make check:  ruff (rules F, E, B, I) over the tree, mypy over the library as it installs
#              (tools/typecheck.py: a non-editable install into build/typecheck, since mypy
#              cannot follow the editable install's package-dir mapping), the layer order
#              (tests/test_layers.py). Zero findings; .ci/run runs it before make test.
# make docs:   the Sphinx site in out/docs/ (tools/build_docs.py): offline (MathJax from the
#              site, tools/check_offline.py over the result), warnings as errors, the gallery's
#              examples run; .ci/run runs it after make test.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
OUT    ?= out/report
STAMP  := $(VENV)/.installed

.PHONY: report test test-fast check docs bench install clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip setuptools wheel

$(STAMP): $(BIN)/python pyproject.toml
	$(BIN)/python -m pip install --quiet -e ".[test]"
	touch $(STAMP)

install: $(STAMP)

report: $(STAMP)
	$(BIN)/quadadrc report --out $(OUT)

# Both cores: the library's tests (with the report built beside them) and the command line's
# at once (tools/run_tests.py); `$(BIN)/python -m pytest` runs the same tests in one process.
test: $(STAMP)
	$(BIN)/python tools/run_tests.py

test-fast: $(STAMP)
	$(BIN)/python -m pytest -q -m "not slow and not cli"

CHECK_STAMP := $(VENV)/.installed-check

$(CHECK_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -e ".[test,check]"
	touch $(CHECK_STAMP)

check: $(CHECK_STAMP)
	$(BIN)/ruff check .
	$(BIN)/python tools/typecheck.py
	$(BIN)/python -m pytest -q -p no:cacheprovider tests/test_layers.py

DOCS_STAMP := $(VENV)/.installed-docs

$(DOCS_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet -e ".[test,docs]"
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	$(BIN)/python tools/build_docs.py

bench: $(STAMP)
	mkdir -p out
	$(BIN)/python -m pip install --quiet -e ".[test,bench]"
	OPENBLAS_NUM_THREADS=1 $(BIN)/python benchmarks/compiled.py --json out/bench_compiled.json
	OPENBLAS_NUM_THREADS=1 $(BIN)/python benchmarks/sundials_direct.py --json out/bench_sundials.json
	$(BIN)/python benchmarks/codegen_step.py
	$(BIN)/python benchmarks/peers.py --json out/bench_peers.json
	$(BIN)/python benchmarks/user_calls.py --json out/bench_user_calls.json

clean:
	rm -rf $(VENV) out build *.egg-info .pytest_cache
	rm -rf docs/generated docs/auto_examples docs/sg_execution_times.rst
