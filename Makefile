# The lab's two entry points. Each creates the virtual environment on first use.
#   make serve   set up, then launch the lab in the browser (http://127.0.0.1:8080)
#   make test    set up (Python packages and Debian's chromium), then run every test
PYTHON ?= python3
VENV   := .venv
BIN    := $(VENV)/bin
STAMP  := $(VENV)/.installed
HOST   ?= 127.0.0.1
PORT   ?= 8080

.PHONY: serve test lint format bench chromium clean

$(STAMP): pyproject.toml
	$(PYTHON) -m venv $(VENV)
	$(BIN)/pip install --quiet --upgrade pip
	$(BIN)/pip install --quiet -e '.[test,bench,cluster]'
	touch $(STAMP)

serve: $(STAMP)
	$(BIN)/l1lab serve --host $(HOST) --port $(PORT)

chromium:
	@bash scripts/ensure-chromium

test: $(STAMP) chromium
	$(BIN)/ruff check lab tests benchmarks
	$(BIN)/ruff format --check lab tests benchmarks
	$(BIN)/python -m pytest
	$(BIN)/l1lab bench --quick --json bench-quick.json

lint: $(STAMP)
	$(BIN)/ruff check lab tests benchmarks
	$(BIN)/ruff format --check lab tests benchmarks

format: $(STAMP)
	$(BIN)/ruff format lab tests benchmarks
	$(BIN)/ruff check --fix lab tests benchmarks

bench: $(STAMP)
	$(BIN)/l1lab bench

clean:
	rm -rf $(VENV) build *.egg-info .pytest_cache .ruff_cache
