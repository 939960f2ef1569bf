# cluttersearch: `make demo` runs the baseline agent on scene D1; `make test` runs the tests.
PYTHON ?= python3
VENV ?= .venv
BIN := $(VENV)/bin

$(BIN)/activate:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip

.PHONY: install install-test demo test lint bench
install: $(BIN)/activate
	$(BIN)/pip install --quiet -e .
	@$(MAKE) --no-print-directory $(VENV)/.kernels-compiled

install-test: $(BIN)/activate
	$(BIN)/pip install --quiet -e '.[test]'
	@$(MAKE) --no-print-directory $(VENV)/.kernels-compiled

# numba compiles each kernel on its first call; compile them once per change of the sources
$(VENV)/.kernels-compiled: $(shell find src -name '*.py')
	$(BIN)/python -m cluttersearch.warmup
	@touch $@

demo: install
	$(BIN)/cluttersearch demo

test: install-test
	$(BIN)/ruff check src tests benchmarks examples tools
	$(BIN)/python -m pytest -q -n auto --dist loadgroup --durations=15

bench: $(BIN)/activate
	$(BIN)/pip install --quiet -e '.[bench]'
	$(BIN)/python benchmarks/bench_step.py
	$(BIN)/python benchmarks/bench_execution.py
	$(BIN)/python benchmarks/bench_observe.py
	$(BIN)/python benchmarks/bench_ik.py
	$(BIN)/python benchmarks/bench_integration.py
	$(BIN)/python benchmarks/bench_motion.py
