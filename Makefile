# Quick start: `make demo` (main job) and `make test` (all tests). Both install what they need.
VENV := .venv
PY := $(VENV)/bin/python

.PHONY: install demo test test-fast bench leaderboard baseline clean

install:
	@bash scripts/setup_env.sh

demo: install
	$(PY) -m mhhi demo

# All tests, one pytest-xdist worker per core (TEST_JOBS=0: in this process); a file's tests stay
# in one worker (module fixtures are built once), the CI suite's bench once per run (tests/conftest.py).
TEST_JOBS ?= auto
test: install
	$(PY) -m pytest -q -n $(TEST_JOBS) --dist loadfile

# The quick loop: every test not marked slow (no rendering, no tracking over frames, no CI suite).
test-fast: install
	$(PY) -m pytest -q -m "not slow"

bench: install
	$(PY) -m pytest -q tests/benchmarks --benchmark-enable --benchmark-only --benchmark-columns=min,median,max,rounds

# The CI suite's leaderboard, committed under leaderboards/ci/; `make baseline` also rewrites
# the CI gate's baseline (leaderboards/baseline.json) from the same results.
leaderboard: install
	$(PY) -m mhhi bench benchmark/suites/ci.toml --out out/ci
	$(PY) -m mhhi leaderboard build out/ci --out leaderboards/ci --title "CI suite (benchmark/suites/ci.toml)"

baseline: leaderboard
	$(PY) -m mhhi leaderboard baseline out/ci --baseline leaderboards/baseline.json

clean:
	rm -rf $(VENV) .pytest_cache .benchmarks build *.egg-info
