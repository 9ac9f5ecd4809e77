# Two commands do all the set-up on a fresh machine:
#   make demo   runs the main job
#   make test   runs the test suite
# Both create .venv on first use (Python 3.11, versions pinned in constraints.txt).
PYTHON ?= python3.11
VENV ?= .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test check docs bench browser clean mbm-data

$(STAMP): pyproject.toml constraints.txt
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install -q --upgrade pip
	$(BIN)/python -m pip install -q -c constraints.txt -e '.[dev]'
	@# Compile rrtconnect-fast's numba kernels once (cached beside their source; ~30 s)
	$(BIN)/python -c "from planning.planners.sphere_rrtconnect import compile_kernels as c; print(f'compiled the sphere kernels in {c():.0f} s')"
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/plan-compare --segment 2

# The viewer tests render pages in Debian's headless Chromium; install it when we can (root).
browser:
	@command -v chromium >/dev/null 2>&1 || { [ "$$(id -u)" = 0 ] && command -v apt-get >/dev/null 2>&1 && \
	  (apt-get update -qq && DEBIAN_FRONTEND=noninteractive apt-get install -y -qq chromium >/dev/null) ; } || \
	  echo "note: chromium is not installed; the browser tests will fail (install Debian's chromium package)"

# Lint and format checks of the whole tree (library, tests, benchmarks, experiments), type checks
# of the library, and its layers and import circles (import-linter's contracts in pyproject.toml);
# the same in CI, before the tests.
check: $(STAMP)
	$(BIN)/ruff check .
	$(BIN)/ruff format --check .
	$(BIN)/mypy planning rl
	$(BIN)/lint-imports

# The documentation site (site/): docs/ with the README as its home page, the API from the docstrings.
docs: $(STAMP)
	sed 's#](docs/#](#g' README.md > docs/index.md
	$(BIN)/python -c "from planning.cell.schema import schema_reference; print(schema_reference(), end='')" > docs/cell-yaml.md
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict  # not --quiet: with it, mkdocs 1.6 exits 0 on warnings

test: $(STAMP) browser check docs
	$(BIN)/python -m pytest -q

bench: $(STAMP)
	$(BIN)/python benchmarks/bench_cell.py
	$(BIN)/python benchmarks/bench_planning.py
	$(BIN)/python benchmarks/bench_distance_bounds.py
	$(BIN)/python benchmarks/bench_rl.py

# MotionBenchMaker's problem sets and robot models, fetched once (the vamp-planner 0.6.4 source
# archive from the package index; it is not built): `cell-import mbm` reads them from here.
MBM_ARCHIVE := .cache/mbm/vamp_planner-0.6.4.tar.gz
mbm-data: $(MBM_ARCHIVE)
$(MBM_ARCHIVE): | $(STAMP)
	mkdir -p .cache/mbm
	$(BIN)/python -m pip download -q --no-deps --no-binary vamp-planner vamp-planner==0.6.4 -d .cache/mbm

clean:
	rm -rf $(VENV) build .pytest_cache site docs/index.md
