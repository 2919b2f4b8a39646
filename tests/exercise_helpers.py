"""What the exercise and grading tests share: the exercises' folder and the teacher's solutions."""

from __future__ import annotations

import importlib.util
from pathlib import Path

EXERCISES_DIR = Path(__file__).parents[1] / "notebooks" / "exercises"


def load_solutions():
    """notebooks/exercises/solutions.py as a module (it is not part of the package)."""
    spec = importlib.util.spec_from_file_location("solutions", EXERCISES_DIR / "solutions.py")
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module
