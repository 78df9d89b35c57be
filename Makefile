# Two commands, each sets itself up on a fresh machine:
#   make demo   - create .venv, install gsph, run the Sod method comparison (out/sod_demo.*)
#   make test   - create .venv, install gsph with test extras, lint (ruff), run the test suite
PYTHON ?= python3
VENV   ?= .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: demo test bench clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[test,plot,dist]"
	touch $(STAMP)

demo: $(STAMP)
	mkdir -p out
	$(BIN)/gsph compare studies/sod_demo.toml -o out/sod_demo.nc --png out/sod_demo.png --overwrite
	$(BIN)/gsph report out/sod_demo.nc

test: $(STAMP)
	$(BIN)/python -m pip install --quiet --no-deps ./docs/examples/gsph-lucy  # the example plugin (docs/plugins.md)
	$(BIN)/ruff check .
	$(BIN)/python -m pytest

bench: $(STAMP)
	$(BIN)/python -m bench

clean:
	rm -rf out .pytest_cache
