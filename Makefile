PYTHON ?= python3
VENV ?= .venv
PY := $(VENV)/bin/python
STAMP := $(VENV)/.installed

.PHONY: demo test lint bench clean

$(STAMP): pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet -e ".[test]"
	$(PY) -m compileall -q voabench >/dev/null
	touch $(STAMP)

demo: $(STAMP)
	$(VENV)/bin/voabench run configs/paper.yaml --out results/demo --jobs 2

test: $(STAMP)
	$(VENV)/bin/ruff format --check voabench tests benchmarks scripts
	$(PY) -m pytest -q

lint: $(STAMP)
	$(VENV)/bin/ruff check voabench tests benchmarks scripts
	$(VENV)/bin/ruff format --check voabench tests benchmarks scripts

bench: $(STAMP)
	$(VENV)/bin/voabench bench --out results/bench

clean:
	rm -rf results/demo results/bench .pytest_cache
