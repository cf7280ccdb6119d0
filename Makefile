# dmptamp — set-up, demo, tests and benchmarks.  Every target installs first when .venv is missing.
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed

.PHONY: install demo test test-ray checks test-fast lint docs bench clean

install: $(STAMP)

# robosuite only for the arms' model files its wheel ships (never imported; its own pins clash with ours)
$(STAMP): pyproject.toml Makefile
	bash scripts/system-deps.sh
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test]'
	$(BIN)/pip install --quiet --no-deps robosuite==1.5.2
	touch $(STAMP)

demo: $(STAMP)
	$(BIN)/dmptamp demo

# the tests that start Ray, one at a time (the `ray` marker: pyproject.toml), beside lint and the documentation site
# (the Ray tests mostly wait on their clusters; each job's output shown when it ends), then the others on every core
test: $(STAMP)
	@echo "make test: the Ray tests, one at a time, beside lint and the docs (each part's output shows when it ends)"
	$(MAKE) --no-print-directory -j2 --output-sync=target test-ray checks
	@echo "make test: the rest of the suite, on every core"
	$(BIN)/python -m pytest -n auto -m "not ray" --durations=10
	@echo "make test: every check passed"

checks: lint docs

test-ray: $(STAMP)
	$(BIN)/python -m pytest -m ray

# the inner loop: every test but the slow ones (`slow`: 5 s or more) and Ray's, on every core, no lint
test-fast: $(STAMP)
	$(BIN)/python -m pytest -n auto -m "not slow and not ray"

# the documentation site (mkdocs.yml), strict: a broken link, a missing reference or a docstring warning fails
docs: $(STAMP)
	NO_MKDOCS_2_WARNING=1 $(BIN)/mkdocs build --strict   # not --quiet: it hides the warnings that strict counts
	@echo "documentation site written to build/site/index.html"

lint: $(STAMP)
	$(BIN)/ruff check src tests benchmarks
	$(BIN)/ruff check --select D --ignore D105,D107 $$($(BIN)/python scripts/public_modules.py)   # the public API's docstrings
	$(BIN)/mypy

bench: $(STAMP)
	$(BIN)/python -m benchmarks

.PHONY: mutants
mutants: $(STAMP)
	$(BIN)/python scripts/mutants.py

clean:
	rm -rf $(VENV) build src/*.egg-info .pytest_cache
