# The commands of the README: `make demo` and `make test` (what CI runs); `make check` is the fast tier
# of the development loop (docs/testing.md).
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test check lint bench clean bytecode

# pytest-xdist workers: one per core; `make test JOBS=0` runs the tests in this process (docs/testing.md).
JOBS ?= auto
PYTEST := $(BIN)/python -m pytest -n $(JOBS) --dist loadgroup

$(STAMP): pyproject.toml constraints.txt learn/mdp/_observe_core.pyx learn/mdp/_pairwise_core.pyx learn/mdp/_shield_core.pyx swa/_core.pyx swa/_core.pxd swa/_improve.pyx swa/_search.pyx traffic/_deadlock.pyx traffic/_shared_bound.pyx
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q -c constraints.txt setuptools wheel
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[dev]'
	touch $(STAMP)

# The modules' bytecode, as an installed wheel has it: an editable install has none, and where
# PYTHONDONTWRITEBYTECODE is set every start compiled every module again (docs/benchmarks.md, "Parsing
# and start-up"). Only changed sources are compiled again (0.07 s when none is).
bytecode: $(STAMP)
	$(BIN)/python -m compileall -q swa traffic learn >/dev/null

demo: bytecode
	$(BIN)/swa check models/jobshop/ft3.swa --optimal
	$(BIN)/traffic solve models/traffic/paper.yaml --plot plan.png
	$(BIN)/learn dataset --instances 4 --out data/demo --timeout 10 --seed 3 --margin 1
	$(BIN)/learn dataset --verify data/demo
	rm -rf runs/demo
	$(BIN)/learn train --algo td3bc --dataset data/demo --steps 500 --eval-interval 500 --eval-episodes 10 \
		--out runs/demo --no-progress
	$(BIN)/learn eval runs/demo --episodes 20

test: bytecode
	$(BIN)/ruff check .
	$(PYTEST)

check: bytecode
	$(BIN)/ruff check .
	$(PYTEST) -m "not slow"

bench: bytecode
	$(BIN)/python bench/swa_bench.py

clean:
	rm -rf $(VENV) build dist *.egg-info
