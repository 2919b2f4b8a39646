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

.PHONY: demo test test-all lint format bench clean book book-teacher book-shots lab release grade

$(VENV)/.installed-run: pyproject.toml
	test -x $(PY) || $(PYTHON) -m venv $(VENV)
	$(PY) -m pip install --quiet --upgrade pip
	$(PY) -m pip install --quiet "$(TORCH_SPEC)"
	$(PY) -m pip install --quiet -e .
	touch $@

# The ray extra too, for tests/test_ray.py (about 10 s to install), the book extra, for
# tests/test_book.py, and the grade extra (empty: grading needs nothing more). The torch pin
# is repeated so that no extra can pull another torch.
$(VENV)/.installed-dev: $(VENV)/.installed-run
	$(PY) -m pip install --quiet -e ".[dev,ray,book,grade]" "$(TORCH_SPEC)"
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

# Every speed benchmark (about 40 min on 2 cores), run as modules from the repository root;
# the raw output goes to runs/bench/results.txt, the curated tables to docs/benchmarks.md.
# The torch pin is repeated so that installing stable-baselines3 cannot pull another torch.
bench: $(VENV)/.installed-dev
	$(PY) -m pip install --quiet -e ".[bench,ray]" "$(TORCH_SPEC)"
	mkdir -p runs/bench
	$(PY) -m benchmarks.common | tee runs/bench/results.txt
	set -o pipefail; for f in benchmarks/speed/bench_*.py; do m=$${f%.py}; m=$${m//\//.}; \
		echo "== $$m" | tee -a runs/bench/results.txt; \
		$(PY) -m $$m 2>&1 | tee -a runs/bench/results.txt || exit 1; done

# The student site in build/book/html (open build/book/html/index.html): the four lessons
# executed, the exercises unsolved, the results; offline, MathJax included; no page of the
# teacher's guide. Full mode by default (about 4 min on 2 idle cores);
# `REVO_LITE_QUICK=1 make book` for the quick mode the test builds. Any Sphinx warning fails
# the build. `make book-teacher`: the teacher's site in build/book-teacher/html, the same plus
# the guide (notebooks/TEACHERS.md, the answers, the exam bank, the capstone), for teachers
# only: do not publish it where students can read it.
BOOK := build/book
BOOK_TEACHER := build/book-teacher
SPHINX := $(VENV)/bin/sphinx-build -E -W --keep-going -q -b html -c book
book: $(VENV)/.installed-dev
	$(SPHINX) -d $(BOOK)/doctrees . $(BOOK)/html
	@echo "The student site: $(BOOK)/html/index.html"

book-teacher: $(VENV)/.installed-dev
	$(SPHINX) -t teacher -d $(BOOK_TEACHER)/doctrees . $(BOOK_TEACHER)/html
	@echo "The teacher's site: $(BOOK_TEACHER)/html/index.html"

# One full-page PNG per page of the student site in build/book-shots, by headless Chromium
# (Debian's package, installed here if missing; needs root). Builds the site first if it is
# not there.
book-shots: $(VENV)/.installed-dev
	test -f $(BOOK)/html/index.html || $(MAKE) book
	command -v chromium >/dev/null || { apt-get update && apt-get install -y chromium; }
	$(PY) book/shots.py $(BOOK)/html build/book-shots

# JupyterLab on the lessons (the lab extra; the torch pin repeated). As root (a container),
# with --allow-root, which Jupyter asks for there. LAB_ARGS="--no-browser --port 8899" passes
# options on.
$(VENV)/.installed-lab: $(VENV)/.installed-run
	$(PY) -m pip install --quiet -e ".[lab]" "$(TORCH_SPEC)"
	touch $@

lab: $(VENV)/.installed-lab
	$(VENV)/bin/jupyter lab notebooks/ $(if $(filter 0,$(shell id -u)),--allow-root) $(LAB_ARGS)

# The release (revo_lite/teaching/release.py): dist/student, what students get (the lessons,
# the unsolved exercises notebook, the package as a wheel; no solution, answer or guide); it
# replaces only folders an earlier release wrote. Then every notebook in SUBMISSIONS graded,
# each in a sandbox of its own, into GRADES (a CSV) and a feedback file per submission.
$(VENV)/.installed-grade: $(VENV)/.installed-run
	$(PY) -m pip install --quiet -e ".[grade]" "$(TORCH_SPEC)"
	touch $@

release: $(VENV)/.installed-grade
	$(PY) -m revo_lite.teaching.grade release --out dist

GRADES ?= grades.csv
grade: $(VENV)/.installed-grade
	test -n "$(SUBMISSIONS)" || { echo "usage: make grade SUBMISSIONS=folder [GRADES=grades.csv]"; exit 2; }
	$(PY) -m revo_lite.teaching.grade grade "$(SUBMISSIONS)" --out "$(GRADES)"

clean:
	rm -rf $(VENV) runs build .pytest_cache .hypothesis
