# granfric: every target creates .venv from nothing (only python3 needed) and installs into it.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
OUT    ?= report

.PHONY: demo test test-fast lint tex bench exports derived notebooks clean help

help:
	@echo "make demo       build the report (derivations, checks, stability, Hopf, figures) into $(OUT)/"
	@echo "make test       set up .venv and run the whole test suite"
	@echo "make test-fast  the suite without the tests marked slow (the edit-test loop: about 3 minutes warm)"
	@echo "make lint       ruff over the whole tree and mypy over the public modules (part of make test)"
	@echo "make bench      run every script in benchmarks/ (speed as ratios against baselines, work-precision, hysteresis window)"
	@echo "make exports    regenerate derivations/out/ (commit the result)"
	@echo "make derived    regenerate the built-in models' shipped generated modules, granfric/analysis/derived/ (commit the result)"
	@echo "make notebooks  rebuild the notebooks from their generator scripts"

# --no-compile: the packages' bytecode is written on first import, for the modules imported only (an empty
# .venv: 32 s to install instead of 70 s, and 4 s more on the first import of everything the tests use)
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet --no-compile -e '.[test]'
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/granfric report --out $(OUT) --notebooks

# The LZH2000 kernels compile (tools/warm_kernels.py, two processes) while ruff, mypy and the TeX and
# Chromium checks run; then the suite runs on two workers (pytest-xdist), a test file per worker at a
# time and the report tests together (tests/conftest.py).
test: $(STAMP)
	@$(BIN)/python tools/warm_kernels.py & warm=$$!; \
	$(MAKE) --no-print-directory lint tex && sh tools/ensure_chromium.sh; status=$$?; \
	wait $$warm || echo "tools/warm_kernels.py failed: the tests compile the kernels themselves"; exit $$status
	$(BIN)/python -m pytest -n 2 --dist loadgroup --durations=30

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/mypy

tex:
	@sh tools/ensure_tex.sh

# the edit-test loop: every layer without the tests marked slow (the quick report, notebooks, browser, long
# scipy references, convergence studies), on two workers; the kernels are compiled first (a few seconds warm)
test-fast: $(STAMP)
	@$(BIN)/python tools/warm_kernels.py
	$(BIN)/python -m pytest -n 2 --dist loadgroup -m "not slow"

bench: $(STAMP)
	@for b in benchmarks/*.py; do echo "== $$b"; $(BIN)/python $$b || exit 1; done

exports: $(STAMP)
	$(BIN)/python derivations/generate.py

derived: $(STAMP)
	$(BIN)/python tools/ship_derived.py

notebooks: $(STAMP)
	@for s in notebooks/_build_*.py; do $(BIN)/python $$s || exit 1; done

clean:
	rm -rf $(VENV) $(OUT) .pytest_cache
