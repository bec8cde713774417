# Two commands are all the set-up: `make demo` and `make test`. Each creates .venv when missing
# and installs what it needs (re-installing only when pyproject.toml changes).
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
CORE   := $(VENV)/.installed-core
TEST   := $(VENV)/.installed-test
TASK   ?= bddl/kitchen_bowl_in_drawer.bddl

.PHONY: demo test lint typecheck pytest bench clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

$(CORE): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e .
	touch $@

$(TEST): pyproject.toml | $(BIN)/python
	$(BIN)/python -m pip install --quiet -e '.[dev,libero,planners]'
	touch $@ $(CORE)

demo: $(CORE)
	$(BIN)/python examples/demo.py $(TASK)

lint: $(TEST)
	$(BIN)/ruff check aas_plan tests benchmarks examples

typecheck: $(TEST)
	$(BIN)/mypy aas_plan

pytest: $(TEST)
	AAS_REQUIRE_LIBERO=1 $(BIN)/python -m pytest

test: lint typecheck pytest

bench: $(TEST)
	$(BIN)/python benchmarks/parse.py
	$(BIN)/python benchmarks/plan.py
	$(BIN)/python benchmarks/htn.py
	$(BIN)/python benchmarks/verify.py

clean:
	rm -rf $(VENV) .pytest_cache .mypy_cache .ruff_cache .hypothesis
