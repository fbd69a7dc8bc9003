# handeye: `make demo` runs the pipeline on sample_data/, `make test` the tests.
# Both create .venv and install the pinned environment (constraints.txt) on first use.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed-stamp
OUT    := out
SEED   := 0

.PHONY: all venv test test-all demo demo-golden lint typecheck bench validate sample-data clean

all: test

$(STAMP): pyproject.toml constraints.txt
	test -x $(BIN)/python || $(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --disable-pip-version-check -c constraints.txt -e '.[dev]'
	touch $(STAMP)

venv: $(STAMP)

# One BLAS thread per test process: two xdist workers share the cores instead of fighting over them.
# --dist loadgroup: each test goes to the first free worker, except those sharing a module- or
# session-scoped fixture, which tests/conftest.py puts in one xdist_group (the fixture runs once).
PYTEST := OMP_NUM_THREADS=1 OPENBLAS_NUM_THREADS=1 MKL_NUM_THREADS=1 $(BIN)/python -m pytest -q -p no:cacheprovider \
	-n auto --dist loadgroup

# The default suite; the seeded Monte-Carlo tests at their full seed counts are marked `slow`.
test: venv
	$(PYTEST)

# Everything, the `slow` tests included.
test-all: venv
	$(PYTEST) -m ''

lint: venv
	$(BIN)/ruff check handeye_cli tests bench
	$(BIN)/ruff format --check handeye_cli tests bench

# mypy with pyproject.toml's [tool.mypy]: the package, strict on core/ (issue 9 item 7).
typecheck: venv
	$(BIN)/mypy

bench: venv
	$(BIN)/python bench/bench.py

# Every real set of ../shared/real-data from its own files through the CLI, next to the published
# results and OpenCV's methods: writes docs/validation.md (says so and exits 0 without ../shared).
validate: venv
	$(BIN)/python bench/validate.py

# The demo works on copies in $(OUT)/ and never touches sample_data/.
# The whole pipeline on both sample sessions: detect, filter, solve, evaluate, grasp.
demo: venv
	HANDEYE=$(BIN)/handeye bash scripts/demo.sh $(OUT)

# Keeps the demo's text outputs as tests/golden/demo/ (tests/cli/test_demo_outputs.py compares with them):
# run it when a change of behaviour is meant, and read the diff before committing it.
demo-golden: venv
	$(BIN)/python tests/golden/regenerate.py

# Regenerates sample_data/ bit for bit (same seed, pinned environment).
sample-data: venv
	$(BIN)/handeye simulate sample_data/e2h_parallel4/scenario.yaml -q --seed $(SEED) \
	    -o sample_data/e2h_parallel4/session.mcap
	$(BIN)/handeye simulate sample_data/eih_arm6_stereo/scenario.yaml -q --seed $(SEED) \
	    -o sample_data/eih_arm6_stereo/session

clean:
	rm -rf $(OUT) .pytest_cache
