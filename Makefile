# Two commands set everything up on a fresh machine with Python 3.11 and make:
#   make demo   fits the ten-ring shader to the bundled five-ring logo (about a minute)
#   make test   runs the test suite
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test lint format bench clean

$(STAMP): pyproject.toml
	@test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e '.[dev]'
	@touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/dirax fit olympic_rings --target examples/targets/olympic_rings.png \
		--size 240x160 --restarts 4 --iters 400 --out out/demo
	@echo "demo: out/demo/compare.png shows target | start | fit | difference"

# two workers (pytest-xdist), each running whole files so that module-scoped fixtures (compiled
# fits, tunes) are built once: 890 s -> 506 s of pytest on 2 cores, the same 1656 tests
test: $(STAMP)
	$(PY) -m pytest -n 2 --dist loadfile

lint: $(STAMP)
	$(VENV)/bin/ruff check src tests benchmarks examples
	$(VENV)/bin/ruff format --check src tests benchmarks examples
	$(VENV)/bin/mypy src

format: $(STAMP)
	$(VENV)/bin/ruff format src tests benchmarks examples
	$(VENV)/bin/ruff check --fix src tests benchmarks examples

bench: $(STAMP)
	$(PY) benchmarks/render_throughput.py

clean:
	rm -rf $(VENV) out .pytest_cache
