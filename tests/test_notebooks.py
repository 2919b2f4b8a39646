"""Notebooks are stripped of outputs and in sync with their jupytext .py pairs.

(`make test` also *executes* every notebook in quick mode: tests/test_lessons.py.)
"""

import json
from pathlib import Path

import jupytext
import pytest

NOTEBOOKS = sorted((Path(__file__).parents[1] / "notebooks").rglob("*.ipynb"))


def cells(nb):
    return [
        (c["cell_type"], c["source"].strip(), tuple(c.get("metadata", {}).get("tags", [])))
        for c in nb["cells"]
    ]


def test_there_are_the_four_lessons_and_the_exercises():
    names = {p.stem for p in NOTEBOOKS}
    assert {"01_vehicle_dynamics", "02_vod", "03_ddpg", "04_prior_knowledge", "exercises"} <= names


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_is_stripped(notebook):
    raw = json.loads(notebook.read_text())
    for cell in raw["cells"]:
        if cell["cell_type"] == "code":
            assert cell.get("outputs") == [], f"{notebook.name} has outputs: run nbstripout"
            assert cell.get("execution_count") is None


@pytest.mark.parametrize("notebook", NOTEBOOKS, ids=[p.stem for p in NOTEBOOKS])
def test_notebook_and_py_pair_are_in_sync(notebook):
    pair = notebook.with_suffix(".py")
    assert pair.exists(), f"{notebook.name} has no .py pair"
    assert cells(jupytext.read(notebook)) == cells(jupytext.read(pair)), (
        f"{notebook.name} and {pair.name} differ: run `jupytext --sync {pair}`"
    )
