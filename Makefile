# The lab's entry points. Each creates the virtual environment on first use, installing the
# exact versions of constraints.txt (the lock; `make lock` refreshes it).
#   make serve        set up, then launch the lab in the browser (http://127.0.0.1:8080)
#   make test         set up (Python packages and Debian's chromium), then lint, type-check and
#                     run the tests CI runs: all but those marked slow (a fresh clone on
#                     2 cores, quiet: 9.5-10.6 min in all, 6.4-7.3 of it pytest)
#   make test-all     the same, then the slow tier too: browser sequences of a class, two pages
#                     at once, soak and thirty clients, JupyterHub, the installed wheel, the
#                     cflib flights, ten-seed studies (about 8 min more on 2 cores)
#   make test-core    the simulation core's tests only (model, sim, control, analysis,
#                     estimation, the API and the architecture checks): no lessons, browser,
#                     link, CLI processes or slow runs
#   make test-floors  every test in a second environment at pyproject.toml's lowest versions
#   make lint         ruff and the type checker (mypy, configured in pyproject.toml)
#   make warm         compile the lab's code into the compile cache, a group per core
#   make lock         re-resolve constraints.txt from pyproject.toml's ranges
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
LOCK   := constraints.txt
HOST   ?= 127.0.0.1
PORT   ?= 8080
FLOORS := .venv-floors
# pytest-xdist: one worker per core; a test file's tests share one worker (its module fixtures,
# e.g. one lab server and one Chromium, are built once)
WORKERS ?= auto
PYTEST  := -m pytest -n $(WORKERS) --dist loadfile
# the simulation core's tests (make test-core)
CORE    := tests/model tests/sim tests/control tests/analysis tests/estimation tests/test_api.py \
           tests/test_layers.py tests/test_style.py tests/test_types.py tests/test_text.py

.PHONY: serve test test-all test-core test-floors lint format bench chromium lock clean docs warm

# --no-compile: Python compiles a module when it is first imported instead of pip compiling
# every installed module first (measured: a new venv in 48 s instead of 101 s)
$(STAMP): pyproject.toml $(LOCK)
	@$(PYTHON) scripts/check-lock $(LOCK)
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet -c $(LOCK) --upgrade pip
	$(BIN)/pip install --quiet --no-compile -c $(LOCK) -e '.[test,bench,cluster,link,jupyter]'
	touch $(STAMP)

serve: $(STAMP)
	$(BIN)/l1lab serve --host $(HOST) --port $(PORT)

chromium:
	@bash scripts/ensure-chromium

# lint and warm side by side: the type checker on one core while the compiler fills the
# cache on the others, so that no test worker or process a test starts compiles it again
test: $(STAMP) chromium
	$(MAKE) --no-print-directory -j2 lint warm
	$(BIN)/python $(PYTEST) -m "not slow" --durations=15
	$(BIN)/l1lab bench --quick --json bench-quick.json

test-all: test
	$(BIN)/python $(PYTEST) -m slow

test-core: warm
	$(BIN)/python $(PYTEST) -m "not slow" $(CORE)

# compile the lab's code into the compile cache (l1lab warm), every group on its own core
warm: $(STAMP)
	$(BIN)/l1lab warm

test-floors: chromium
	@$(PYTHON) scripts/check-lock $(LOCK)
	rm -rf $(FLOORS)
	$(PYTHON) -m venv $(FLOORS)
	$(PYTHON) scripts/floors > $(FLOORS)/floors.txt
	$(FLOORS)/bin/pip install --quiet --upgrade pip
	$(FLOORS)/bin/pip install --quiet -c $(FLOORS)/floors.txt -e '.[test,bench,cluster,link,jupyter]'
	$(FLOORS)/bin/ruff check lab tests benchmarks
	$(FLOORS)/bin/ruff format --check lab tests benchmarks
	L1LAB_CONSTRAINTS=$(FLOORS)/floors.txt $(FLOORS)/bin/python $(PYTEST) -p no:cacheprovider

lock:
	bash scripts/lock

docs: $(STAMP)
	$(BIN)/python -m lab.docs

lint: $(STAMP)
	$(BIN)/ruff check lab tests benchmarks
	$(BIN)/ruff format --check lab tests benchmarks
	$(BIN)/mypy
	@echo "type: ignore comments left in lab/: $$(grep -rE '#\s*type:\s*ignore' lab | wc -l)"

format: $(STAMP)
	$(BIN)/ruff format lab tests benchmarks
	$(BIN)/ruff check --fix lab tests benchmarks

bench: $(STAMP)
	$(BIN)/l1lab bench

clean:
	rm -rf $(VENV) $(FLOORS) build *.egg-info .pytest_cache .ruff_cache .mypy_cache
