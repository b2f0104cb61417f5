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

.PHONY: demo compare test lint bench clean-venv pre-commit mutation

$(STAMP): pyproject.toml
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip
	$(BIN)/python -m pip install --quiet "$(TORCH_SPEC)"
	$(BIN)/python -m pip install --quiet -e ".[rl,dev]"
	touch $(STAMP)

demo: $(STAMP)  # a re-run replaces the previous demo's files (--overwrite)
	$(BIN)/bot compare --quick --out $(OUT)/demo --overwrite

compare: $(STAMP)  # the full comparison of docs/results.md (100 episodes per cell; 26 min on 2 quiet CPUs, warm TL cache)
	$(BIN)/bot compare --out $(OUT)/compare_full --overwrite  # interrupted? --resume instead

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy

pre-commit: $(STAMP)  # install the git hooks of .pre-commit-config.yaml
	$(BIN)/pre-commit install

test: lint  # ruff, ruff format, mypy, then the suite
	$(BIN)/python -m pytest -q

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

BENCHMARKS := tl_fields tl_convergence pe_reference reciprocity env_step tma_filter tma_consistency quantization planner rl_budget

# every benchmark with its defaults, each writing out/bench/<name>.json ({"meta", "rows"});
# hours in all on 2 CPUs (the planner's studies dominate): run one with `make bench-<name>`
bench: $(addprefix bench-,$(BENCHMARKS))

bench-%: $(STAMP)
	$(BIN)/python benchmarks/$*.py --json $(OUT)/bench/$*.json

clean-venv:
	rm -rf $(VENV)
