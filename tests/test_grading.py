"""Grading the exercises: the solutions get full marks, the unsolved notebook zero, a typical
mistake loses its exercise's points (named, with its hint in the feedback), the package's own
function scores nothing (tests/test_release.py: the student bundle holds no solution).

The submissions are notebooks made from notebooks/exercises/exercises.py with some stubs
replaced, graded by the real command (otter run on each, in a fresh kernel)."""

import csv
import inspect
from pathlib import Path

import jupytext
import pytest
from exercise_helpers import EXERCISES_DIR, load_solutions

from revo_lite.teaching import exercises, grade, grading

pytest.importorskip("otter", reason="the grade extra (otter-grader) is not installed")


SOLUTION_HEADER = "import math\n\nG = 9.81\n\n\n"  # solutions.py's module-level names


S = load_solutions()


def solution(name: str) -> str:
    """The teacher's solution of exercise `name`, as a student's cell."""
    return SOLUTION_HEADER + inspect.getsource(getattr(S, name))


DEGREES = """
def velocity_limit(kappa, params):
    g = 9.81
    a_lat = min(params.mu * g, g * params.track_m / (2 * params.cg_height_m),
                params.alpha_max_deg / params.roll_gradient_rad_per_mps2)
    with np.errstate(divide="ignore"):
        return np.minimum(np.sqrt(a_lat / np.abs(kappa)), params.v_max_mps)
"""
END_ZERO = """
def backward_pass(v_limit, ds, a_brake):
    v = np.array(v_limit, dtype=float)
    v[-1] = 0.0
    for i in range(len(v) - 2, -1, -1):
        v[i] = min(v[i], np.sqrt(v[i + 1] ** 2 + 2 * a_brake * ds[i]))
    return v
"""
RETURNS_NEW = """
import copy

def soft_update(target_net, net, tau):
    new = copy.deepcopy(target_net)
    with torch.no_grad():
        for t, p in zip(new.parameters(), net.parameters()):
            t.mul_(1 - tau).add_(tau * p)
    return new
"""
TRUNCATED_AS_TERMINAL = """
def critic_target(reward, terminated, truncated, next_q, gamma):
    done = torch.clamp(terminated + truncated, max=1.0)
    return reward + gamma * (1 - done) * next_q
"""
IMPORTS_OWN = "from revo_lite.sim.paths import curvature"
CALLS_OWN = """
from revo_lite.env.methods import revo_a_action as package_action

def revo_a_action(tau_vod, a_agent, k):
    return float(package_action(np.array([tau_vod]), [a_agent], k)[0])
"""

# submission -> {exercise: its cell, in place of the stub}; the others get the solution
SUBMISSIONS = {
    "solved": {},
    "degrees": {"velocity_limit": DEGREES},
    "end_zero": {"backward_pass": END_ZERO},
    "returns_new_network": {"soft_update": RETURNS_NEW},
    "truncated_as_terminal": {"critic_target": TRUNCATED_AS_TERMINAL},
    "packages_own": {"curvature": IMPORTS_OWN, "revo_a_action": CALLS_OWN},
}
MISTAKES = [
    # (submission, the exercise it fails, the hint of that mistake)
    ("degrees", "velocity_limit", "degrees"),
    ("end_zero", "backward_pass", "end_zero"),
    ("returns_new_network", "soft_update", "unchanged"),
    ("truncated_as_terminal", "critic_target", "truncated_as_terminal"),  # the hint ends in '
]


def write_submission(path: Path, answers: dict[str, str] | None) -> None:
    """exercises.py as a notebook, each stub replaced by `answers` (default: the solution);
    answers=None keeps every stub."""
    nb = jupytext.read(EXERCISES_DIR / "exercises.py")
    for cell in nb.cells:
        name = cell.source.split("(")[0].removeprefix("def ")
        if answers is not None and cell.cell_type == "code" and name in exercises.EXERCISES:
            cell.source = answers.get(name) or solution(name)
    jupytext.write(nb, path)


def hint_of(name, mistake):
    (hint,) = {m.hint for m in exercises.EXERCISES[name].mistakes if m.name == mistake}
    return hint


@pytest.fixture(scope="module")
def autograder(tmp_path_factory):
    """An autograder as `release` writes it (tests/test_release.py tests the release)."""
    return grading.write_autograder(tmp_path_factory.mktemp("release") / "autograder")


@pytest.fixture(scope="module")
def graded(autograder, tmp_path_factory):
    """{submission: its CSV row}, and the feedback folder, from one `grade` command."""
    folder = tmp_path_factory.mktemp("submissions")
    write_submission(folder / "unsolved.ipynb", None)
    (folder / "not_a_notebook.ipynb").write_text('{"cells": "none"}')
    for name, answers in SUBMISSIONS.items():
        write_submission(folder / f"{name}.ipynb", answers)
    out = folder.parent / "grades.csv"
    argv = ["grade", str(folder), "--out", str(out), "--autograder", str(autograder)]
    assert grade.main([*argv, "--jobs", "2"]) == 0
    with out.open() as f:
        rows = {Path(row["submission"]).stem: row for row in csv.DictReader(f)}
    return rows, out.with_name("grades_feedback")


def test_the_points_are_stated_for_each_of_the_seven_exercises():
    assert list(grading.POINTS) == list(exercises.EXERCISES)
    assert all(p > 0 for p in grading.POINTS.values())
    assert sum(grading.POINTS.values()) == 15


def test_the_csv_has_a_row_per_submission_and_a_column_per_exercise(graded):
    rows, _ = graded
    assert set(rows) == {"unsolved", "not_a_notebook", *SUBMISSIONS}
    for row in (rows[name] for name in ("unsolved", *SUBMISSIONS)):
        assert list(row) == ["submission", *exercises.EXERCISES, "total", "possible"] + [
            "failed",
            "error",
        ]
        assert float(row["total"]) == sum(float(row[name]) for name in exercises.EXERCISES)
        assert row["possible"] == "15" and row["error"] == ""


def test_the_solutions_get_full_marks(graded):
    rows, _ = graded
    row = rows["solved"]
    assert {name: float(row[name]) for name in grading.POINTS} == grading.POINTS
    assert row["total"] == "15" and row["failed"] == ""


def test_the_unsolved_notebook_gets_zero(graded):
    rows, feedback = graded
    assert rows["unsolved"]["total"] == "0"
    assert rows["unsolved"]["failed"].split() == list(exercises.EXERCISES)
    assert (feedback / "unsolved.txt").read_text().count("not implemented yet") == 7


@pytest.mark.parametrize("submission, name, mistake", MISTAKES)
def test_a_typical_mistake_loses_its_exercise_with_its_hint(graded, submission, name, mistake):
    rows, feedback = graded
    row = rows[submission]
    assert row["failed"] == name and float(row[name]) == 0
    assert float(row["total"]) == 15 - grading.POINTS[name]
    hint = f"  hint:     {hint_of(name, mistake)}\n"
    assert hint in (feedback / f"{submission}.txt").read_text()


def test_the_packages_own_function_scores_nothing(graded):
    """Imported as the answer (curvature) or called by it (the REVO+A action)."""
    rows, feedback = graded
    row = rows["packages_own"]
    assert row["failed"].split() == ["curvature", "revo_a_action"]
    assert float(row["total"]) == 15 - grading.POINTS["curvature"] - grading.POINTS["revo_a_action"]
    text = (feedback / "packages_own.txt").read_text()
    assert "curvature is the package's own function" in text
    assert "calls the package's own function revo_lite.env.methods.revo_a_action" in text


def test_a_missing_function_is_named():
    with pytest.raises(AssertionError, match="defines no function `soft_update`"):
        grading.assert_passes("soft_update", None)


def test_a_file_that_is_no_notebook_gets_zero_and_its_error(graded):
    rows, _ = graded
    row = rows["not_a_notebook"]
    assert row["total"] == "0" and row["error"].startswith("otter run failed: ")


def test_a_folder_that_is_not_there_is_one_line_and_exit_code_2(tmp_path, capsys):
    assert grade.main(["grade", str(tmp_path / "missing")]) == 2
    err = capsys.readouterr().err
    assert err.startswith("grade: error: ") and err.count("\n") == 1
