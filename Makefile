PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
HOST ?= 127.0.0.1
PORT ?= 8000
# pytest-xdist processes; each test file runs whole in one (its module fixtures are built once)
TEST_WORKERS ?= 2

.PHONY: serve test bench lint clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(VENV)/.installed: pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet -e .
	touch $@

$(VENV)/.installed-test: pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet -e '.[test]'
	touch $@

$(VENV)/.installed-bench: pyproject.toml | $(BIN)/python
	$(BIN)/pip install --quiet -e '.[test,bench]'
	touch $@

serve: $(VENV)/.installed
	$(BIN)/slosh-planner serve --host $(HOST) --port $(PORT)

test: $(VENV)/.installed-test
	$(BIN)/python -m pytest -n $(TEST_WORKERS) --dist loadfile

lint: $(VENV)/.installed-test
	$(BIN)/ruff check . && $(BIN)/ruff format --check .

bench: $(VENV)/.installed-bench
	$(BIN)/python bench/shapers.py
	$(BIN)/python bench/latency.py
	$(BIN)/python bench/optimality.py
	$(BIN)/python bench/rotation.py
	$(BIN)/python bench/methods.py
	$(BIN)/python bench/scenes.py
	$(BIN)/python bench/motion_laws.py

clean:
	rm -rf $(VENV) .pytest_cache
