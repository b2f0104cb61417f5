# Two commands do all the set-up: `make demo` (the main job) and `make test` (the suite).
# Both create .venv on first use and reuse it afterwards.
#
# PyTorch is installed first and pinned. The pin finds a CPU wheel on this project's machines (a
# local wheel comes first); from the public index on Linux, torch==2.13.0 is a CUDA build of
# several GB. The CPU-only build: `make test TORCH_INDEX_URL=https://download.pytorch.org/whl/cpu`.

PYTHON ?= python3
VENV ?= .venv
TORCH_SPEC ?= torch==2.13.0
TORCH_INDEX_URL ?=
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
OUT ?= out

.PHONY: demo compare test lint docs bench clean-venv pre-commit mutation

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet "$(TORCH_SPEC)" $(if $(TORCH_INDEX_URL),--index-url "$(TORCH_INDEX_URL)")
	$(BIN)/python -m pip install --quiet -e ".[rl,dev]"
	touch $(STAMP)

demo: $(STAMP)  # a re-run replaces the previous demo's files (--overwrite)
	$(BIN)/bot compare --quick --out $(OUT)/demo --overwrite

compare: $(STAMP)  # the full comparison of docs/results.md (100 episodes per cell; 22 min on 2 quiet CPUs, empty TL cache)
	$(BIN)/bot compare --out $(OUT)/compare_full --overwrite  # interrupted? --resume instead

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

pre-commit: $(STAMP)  # install the git hooks of .pre-commit-config.yaml
	$(BIN)/pre-commit install

test: lint  # ruff, ruff format, mypy, then the suite
	$(BIN)/python -m pytest -q

# the documentation site (mkdocs.yml: docs/ and the API reference from the docstrings) into
# site/ (git-ignored), every warning an error; the tools come with the dev extra (`docs`).
# Browse it with `python3 -m http.server -d site` (or `.venv/bin/mkdocs serve` while editing).
# NO_MKDOCS_2_WARNING silences the banner Material for MkDocs prints on every build: its end
# of life (May 2027), and Zensical, its successor, as the way on.
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/python -m mkdocs build --strict --site-dir site

# mutmut over the core physics, the planner's DP and the simulation core ([tool.mutmut] of
# pyproject.toml; the mutants/ folder it writes is git-ignored), then the simulation core's
# numba kernels and module constants, which mutmut skips, with the JIT off
# (scripts/mutate_kernels.py); the score and the equivalent mutants are in docs/validation.md,
# "Mutation testing". One module: `make mutation MUTANTS="bot_env.costs*"`
MUTANTS ?=
MUTMUT_CHILDREN ?= 2
mutation: $(STAMP)
	$(BIN)/mutmut run --max-children $(MUTMUT_CHILDREN) $(MUTANTS)
	$(BIN)/python scripts/mutate_kernels.py --max-children $(MUTMUT_CHILDREN) $(MUTANTS)
	$(BIN)/mutmut results  # the survivors, if any: `mutmut show NAME` for a diff
	$(BIN)/python scripts/mutation_score.py  # per module, equivalent and message-only left out

BENCHMARKS := tl_fields tl_convergence pe_reference reciprocity env_step numba_start tma_filter tma_consistency quantization planner rl_budget

# every benchmark with its defaults, each writing out/bench/<name>.json ({"meta", "rows"});
# hours in all on 2 CPUs (the planner's studies dominate): run one with `make bench-<name>`
bench: $(addprefix bench-,$(BENCHMARKS))

bench-%: $(STAMP)
	$(BIN)/python benchmarks/$*.py --json $(OUT)/bench/$*.json

clean-venv:
	rm -rf $(VENV)
