# The two commands of the README:
#   make demo   set up (if needed) and run the main job: `ours` on a generated multi-10 episode
#   make test   set up (if needed) and run the whole test suite
VENV := .venv
PY := $(VENV)/bin/python

.PHONY: setup demo test test-unit lint clean

setup:
	bash scripts/setup.sh

demo: setup
	$(VENV)/bin/mopor demo --out outputs/demo

test: setup
	$(PY) -m pytest

test-unit: setup
	$(PY) -m pytest tests/unit

lint: setup
	$(VENV)/bin/ruff check mopor_maniskill tasks policies tests benchmarks

clean:
	rm -rf outputs .pytest_cache
