# Every target creates .venv with pip when it is missing and installs the package into it.
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed
JOBS ?= 2

.PHONY: demo test test-fuzz lint bench mutation install clean

$(BIN)/python:
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --upgrade pip

# Reinstall when the dependency declaration or pins change.
$(STAMP): $(BIN)/python pyproject.toml constraints.txt
	$(BIN)/python -m pip install --quiet -c constraints.txt -e '.[dev,ray,rl]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/gaitgraph demo

# whole modules per worker, longest first (tests/conftest.py LONGEST_FIRST, docs/testing.md)
test: $(STAMP)
	$(BIN)/python -m pytest -n $(JOBS) --dist loadscope --no-loadscope-reorder -q

lint: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .

# Property tests only, fresh random examples, 10x as many (tests/conftest.py, docs/testing.md).
test-fuzz: $(STAMP)
	GAITGRAPH_HYPOTHESIS_PROFILE=fuzz $(BIN)/python -m pytest -q -m hypothesis

# Every bench script, then one table of SPEC §9's goals; non-zero when a goal is missed
# or a script failed (benchmarks/goal_report.py, docs/testing.md). Not part of `make test`.
BENCH_OUT := benchmarks/out
BENCH_SCRIPTS := $(sort $(wildcard benchmarks/bench_*.py))
# the scripts that record goals must each record one (a crash before measuring shows)
GOAL_SCRIPTS = $(shell grep -l record_goal $(BENCH_SCRIPTS))
bench: $(STAMP)
	@rm -rf $(BENCH_OUT); status=0; \
	for f in $(BENCH_SCRIPTS); do echo "== $$f"; $(BIN)/python $$f || status=1; done; \
	echo "== goals"; \
	$(BIN)/python benchmarks/goals.py --expect $(notdir $(GOAL_SCRIPTS)) || status=1; \
	exit $$status

# Mutation testing of the contributions' modules ([tool.mutmut] in pyproject.toml);
# mutants/ is scratch. Slow: hours of CPU on 2 cores (docs/testing.md). Not part of `make test`.
mutation: $(STAMP)
	nice -n 19 $(BIN)/mutmut run --max-children $(JOBS)
	$(BIN)/python benchmarks/mutation_scores.py

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache mutants $(BENCH_OUT)
