# revo_lite developer commands. Everything runs inside .venv, created on demand.
#
# torch: the pin below takes the CPU wheel on the course machines. An unpinned
# torch would pull a multi-GB CUDA build. Elsewhere, override, e.g.
#   make test TORCH_SPEC="torch --index-url https://download.pytorch.org/whl/cpu"

SHELL := /bin/bash
PYTHON ?= python3
VENV := .venv
PY := $(VENV)/bin/python
TORCH_SPEC ?= torch==2.13.0
export MPLBACKEND := Agg

.PHONY: demo test test-all lint format bench clean release grade

$(VENV)/.installed-run: pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet "$(TORCH_SPEC)"
	$(PY) -m pip install --quiet -e .
	touch $@

# The ray extra too, for tests/test_ray.py (about 10 s to install), and the grade extra, for
# tests/test_grading.py. The torch pin is repeated so that no extra can pull another torch.
$(VENV)/.installed-dev: $(VENV)/.installed-run
	$(PY) -m pip install --quiet -e ".[dev,ray,grade]" "$(TORCH_SPEC)"
	touch $@

demo: $(VENV)/.installed-run
	$(VENV)/bin/revo-lite demo

NOTEBOOKS := $(wildcard notebooks/*.ipynb notebooks/exercises/*.ipynb)

# Unit tests; every notebook is executed in quick mode by tests/test_lessons.py.
test: $(VENV)/.installed-dev
	REVO_LITE_QUICK=1 TQDM_DISABLE=1 $(PY) -m pytest -m "not slow" -q tests

test-all: $(VENV)/.installed-dev
	REVO_LITE_QUICK=1 TQDM_DISABLE=1 $(PY) -m pytest -q tests

# ruff (lint + format), notebooks stripped of outputs and in sync with their .py pairs.
lint: $(VENV)/.installed-dev
	$(VENV)/bin/ruff check .
	$(VENV)/bin/ruff format --check .
	$(VENV)/bin/nbstripout --verify $(NOTEBOOKS)
	$(PY) -m pytest -q tests/test_notebooks.py

format: $(VENV)/.installed-dev
	$(VENV)/bin/ruff check --fix .
	$(VENV)/bin/ruff format .

# Every benchmark script (about 40 min on 2 cores); the raw output goes to
# benchmarks/results.txt, the curated tables to docs/benchmarks.md. The torch pin is
# repeated so that installing stable-baselines3 cannot pull another (CUDA) torch.
bench: $(VENV)/.installed-dev
	$(PY) -m pip install --quiet -e ".[bench,ray]" "$(TORCH_SPEC)"
	$(PY) benchmarks/machine.py | tee benchmarks/results.txt
	set -o pipefail; for f in benchmarks/bench_*.py; do \
		echo "== $$f" | tee -a benchmarks/results.txt; \
		$(PY) $$f 2>&1 | tee -a benchmarks/results.txt || exit 1; done

# The exercises (notebooks/exercises/README.md): the student's copy and the autograder in
# dist/exercises; then every notebook in SUBMISSIONS graded into GRADES (a CSV) and a
# feedback file per submission.
$(VENV)/.installed-grade: $(VENV)/.installed-run
	$(PY) -m pip install --quiet -e ".[grade]" "$(TORCH_SPEC)"
	touch $@

release: $(VENV)/.installed-grade
	$(PY) -m revo_lite.teaching.grade release --out dist/exercises

GRADES ?= grades.csv
grade: $(VENV)/.installed-grade
	test -n "$(SUBMISSIONS)" || { echo "usage: make grade SUBMISSIONS=folder [GRADES=grades.csv]"; exit 2; }
	$(PY) -m revo_lite.teaching.grade grade "$(SUBMISSIONS)" --out "$(GRADES)"

clean:
	rm -rf $(VENV) runs .pytest_cache .hypothesis
