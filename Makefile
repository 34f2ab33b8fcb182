# Two commands for a fresh machine (see README):
#   make demo   set everything up, then run the main job
#   make test   set everything up, then run the linter and the tests
PYTHON ?= python3
VENV := .venv
BIN := $(VENV)/bin
STAMP := $(VENV)/.installed

.PHONY: demo test lint install clean diagrams

# --no-compile: pip would byte-compile every module of Drake, PyTorch and Ray
# (half the install's time here); Python compiles the ones a run imports, once,
# and caches them in __pycache__ -- unless PYTHONDONTWRITEBYTECODE is set, as it
# is on these machines: then every process compiles torch again (2 s of a 4 s
# import), and the test suite starts a hundred of them. Make's commands cache it.
unexport PYTHONDONTWRITEBYTECODE
$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-compile -e '.[test]'
	touch $(STAMP)

install: $(STAMP)

demo: $(STAMP)
	$(BIN)/ballbot demo --out demo_out

lint: $(STAMP)
	$(BIN)/python -m ruff check .

# The tests on every core (pytest-xdist): loadgroup keeps the tests of one
# xdist_group mark on one worker (docs/benchmarks.md, "The test suite").
# TEST_WORKERS=0 runs them in this one process; PYTEST_ARGS adds options
# (make test PYTEST_ARGS=--durations=20 lists the slowest tests).
TEST_WORKERS ?= auto
PYTEST_ARGS ?=
# The tests simulate in their own processes, with tcmalloc where it is installed
# (libtcmalloc-minimal4; the ballbot command restarts itself with it): a tenth
# of the suite's time here, and the same results bit for bit (test_allocator.py).
TEST_PRELOAD = $$($(BIN)/python -c 'from ballbot_drake.allocator import find_library; print(find_library("tcmalloc") or "")')
test: lint
	LD_PRELOAD="$(TEST_PRELOAD)$${LD_PRELOAD:+:$$LD_PRELOAD}" $(BIN)/python -m pytest -q -n $(TEST_WORKERS) --dist loadgroup $(PYTEST_ARGS)

diagrams: $(STAMP)
	$(BIN)/ballbot diagrams --out diagrams

clean:
	rm -rf $(VENV) demo_out .pytest_cache

# The documentation site: installs the docs tools (pyproject's `docs` extra)
# into the same .venv and builds site/ with warnings as errors.  The diagram
# page is rendered from the real Drake diagrams at build time
# (docs/hooks/diagrams.py, into build/docs/diagrams); it needs Graphviz's dot.
DOCS_STAMP := $(VENV)/.installed-docs
.PHONY: docs
$(DOCS_STAMP): $(STAMP)
	$(BIN)/python -m pip install --quiet --disable-pip-version-check --no-compile -e '.[docs]'
	touch $(DOCS_STAMP)

docs: $(DOCS_STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict
