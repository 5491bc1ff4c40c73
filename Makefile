# Quick start: `make demo` (main job) and `make test` (all tests). Both install what they need.
VENV := .venv
PY := $(VENV)/bin/python

.PHONY: install demo test bench clean

install:
	@bash scripts/setup_env.sh

demo: install
	$(PY) -m mhhi demo

test: install
	$(PY) -m pytest -q

bench: install
	$(PY) -m pytest -q tests/benchmarks --benchmark-enable --benchmark-only --benchmark-columns=min,median,max,rounds

clean:
	rm -rf $(VENV) .pytest_cache .benchmarks build *.egg-info
