# Two commands do all the set-up: `make demo` (the main job) and `make test` (the suite).
# Both create .venv on first use and reuse it afterwards.
#
# PyTorch is installed first and pinned, so that pip never pulls a multi-GB CUDA build into an
# empty venv; elsewhere, override it: `make test TORCH_SPEC="torch --index-url ..."`.

PYTHON ?= python3
VENV ?= .venv
TORCH_SPEC ?= torch==2.13.0
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out

.PHONY: demo compare test lint bench clean-venv

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet "$(TORCH_SPEC)"
	$(BIN)/python -m pip install --quiet -e ".[rl,dev]"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/bot compare --quick --out $(OUT)/demo

compare: $(STAMP)  # the full comparison of docs/results.md (100 episodes per cell)
	$(BIN)/bot compare --out $(OUT)/compare_full

lint: $(STAMP)
	$(BIN)/ruff check .

test: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python benchmarks/tl_fields.py --json $(OUT)/bench_tl_fields.json
	$(BIN)/python benchmarks/env_step.py --json $(OUT)/bench_env_step.json
	$(BIN)/python benchmarks/tma_filter.py --json $(OUT)/bench_tma_filter.json
	$(BIN)/python benchmarks/planner.py --json $(OUT)/bench_planner.json

clean-venv:
	rm -rf $(VENV)
