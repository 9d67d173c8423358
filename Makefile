# Quick start: `make demo` runs the main scenario, `make test` runs the test suite,
# `make docs` builds the API reference into docs/api/.
# Each creates .venv (and installs the package into it) when it is missing.
PY ?= python3
VENV := .venv
BIN := $(VENV)/bin
DEMO ?= mission

.PHONY: demo test lint docs bench clean

$(BIN)/wheelleg: pyproject.toml
	test -x $(BIN)/python || $(PY) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet -e ".[dev,ray,export,gym,pybullet]"
	touch $@

demo: $(BIN)/wheelleg
	MUJOCO_GL=egl $(BIN)/wheelleg run $(DEMO) --out runs/$(DEMO)

lint: $(BIN)/wheelleg
	$(BIN)/ruff check src tests benchmarks docs examples

test: lint
	$(BIN)/python docs/build_api.py --check
	$(BIN)/python -m pytest -p xdist -n auto --dist worksteal

docs: $(BIN)/wheelleg
	$(BIN)/python docs/build_api.py

bench: $(BIN)/wheelleg
	$(BIN)/python benchmarks/run_all.py

clean:
	rm -rf runs .pytest_cache docs/api
