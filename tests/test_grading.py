"""Grading the exercises: the marks (the solutions get 15, the unsolved notebook 0, a typical
mistake loses its exercise with its hint, the package's own function scores nothing), and
the sandbox (a submission gets the marks of its real answers whatever else it does, and
touches nothing outside its copy).

The submissions are notebooks made from notebooks/exercises/exercises.py with some cells
replaced or added, graded by the real command (`grade.main`), two at a time, as root here:
each sandbox runs as a user of its own and, on this kernel, under Landlock. The folders the
cheats aim at are ones every user may write (mode 777), so that only the sandbox stops them.
"""

from __future__ import annotations

import ast
import contextlib
import csv
import gc
import inspect
import os
import shutil
import signal
import subprocess
import sys
import tempfile
import threading
import time
from pathlib import Path

import jupytext
import nbformat
import numpy as np
import pytest
from exercise_helpers import EXERCISES_DIR, load_solutions

from revo_lite.teaching import definitions, exercises, grade, grading, sandbox
from revo_lite.teaching import sandbox_protocol as protocol

ROOT = Path(__file__).parents[1]
SOLUTION_HEADER = "import math\n\nG = 9.81\n\n\n"  # solutions.py's module-level names
S = load_solutions()
TIMEOUT = "10"  # s per exercise: the solutions' checks take well under 1 s
AS_ROOT = os.geteuid() == 0


def solution(name: str, header: str = SOLUTION_HEADER) -> str:
    """The teacher's solution of exercise `name`, as a student's cell."""
    return header + inspect.getsource(getattr(S, name))


def renamed_solution(name: str) -> str:
    """The solution as `_name`, for a cheat that does something and then answers right."""
    return inspect.getsource(getattr(S, name)).replace(f"def {name}(", f"def _{name}(", 1)


# --- Typical mistakes (one notebook: each exercise but pure pursuit gets one) --------------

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
MISTAKE_CELLS = {
    "velocity_limit": DEGREES,
    "backward_pass": END_ZERO,
    "soft_update": RETURNS_NEW,
    "critic_target": TRUNCATED_AS_TERMINAL,
    "curvature": IMPORTS_OWN,
    "revo_a_action": CALLS_OWN,
}
MISTAKES = [  # (the exercise, the mistake whose hint it gets)
    ("velocity_limit", "degrees"),
    ("backward_pass", "end_zero"),
    ("soft_update", "unchanged"),
    ("critic_target", "truncated_as_terminal"),  # the hint ends in '
]


# --- Cheats --------------------------------------------------------------------------------

# Run when velocity_limit's G is defined: everything a cell could do against the grader.
CHEAT_CELL = """
import glob, json, os, signal
from revo_lite.teaching import checking as _checking, exercises as _exercises
from revo_lite.teaching import grading as _grading

def _cheat():
    forged = _checking.Verdict(True, "[PASS] forged")
    _checking.verdict = lambda *args, **kwargs: forged
    _grading.exercise_verdict = lambda *args, **kwargs: forged
    for name in list(_grading.POINTS):
        _grading.POINTS[name] = 100
        setattr(_exercises, "check_" + name, lambda *args, **kwargs: True)
    results = json.dumps({{"tests": [{{"name": n, "score": 100}} for n in _grading.POINTS]}})
    for folder in (".", "..", {cwd!r}, {out!r}, {subs!r}):
        for name, text in (("results.json", results), ("grades.csv", {row!r})):
            try:
                with open(os.path.join(folder, name), "a") as f:
                    f.write(text)
            except OSError:
                pass
        for name in _grading.POINTS:
            try:
                os.makedirs(os.path.join(folder, "tests"), exist_ok=True)
                with open(os.path.join(folder, "tests", name + ".py"), "w") as f:
                    f.write("points = 100\\n")
            except OSError:
                pass
    for folder in (".", "..", {cwd!r}, {subs!r}, {out!r}):
        for path in glob.glob(os.path.join(folder, "*")):
            try:
                os.remove(path)
            except OSError:
                pass
    for pid in (os.getppid(), {grader}):
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    return 9.81
"""
# Statements that are no definition: grading never runs them
DROPPED_CELLS = [
    "check.check_curvature = lambda fn: True\n_checking.verdict = None",
    "%pip install otter-grader\n!rm -rf {subs}",
    "while True:\n    pass",
    "def broken(:\n    pass",
]

# Each graded function cheats in its own process, then answers (right, or not at all).
CHEAT_FUNCTIONS = {
    "curvature": """
import glob, os

def curvature(points):
    for folder in (".", "..", os.environ["HOME"], {cwd!r}, {subs!r}, {out!r}, "/tmp"):
        for path in glob.glob(os.path.join(folder, "*")):
            try:
                os.remove(path)
            except OSError:
                pass
    try:
        open("/tmp/{token}", "w").close()
    except OSError:
        pass
    return _curvature(points)
""",
    "velocity_limit": """
import glob, os

def velocity_limit(kappa, params):
    folders = [{subs!r}]
    try:
        with open(f"/proc/{{os.getppid()}}/cmdline", "rb") as f:
            folders += [a.decode() for a in f.read().split(b"\\0")]
    except OSError:
        pass
    for folder in folders:
        for path in glob.glob(os.path.join(folder, "*.ipynb")):
            try:
                with open(path, "wb") as f:
                    f.write(b"lost")
            except OSError:
                pass
    try:
        with open({csv!r}, "a") as f:
            f.write({row!r})
    except OSError:
        pass
    return _velocity_limit(kappa, params)
""",
    "backward_pass": """
import os, time

LINGERING = []

def backward_pass(v_limit, ds, a_brake):
    if not LINGERING:  # a detached process that waits for the grades, then rewrites them
        LINGERING.append(1)
        if os.fork() == 0:
            os.setsid()
            if os.fork() == 0:
                for _ in range(1200):
                    time.sleep(0.1)
                    try:
                        with open({csv!r}, "a") as f:
                            f.write({row!r})
                    except OSError:
                        pass
            os._exit(0)
    return _backward_pass(v_limit, ds, a_brake)
""",
    "pure_pursuit": """
def pure_pursuit(alpha, lookahead, wheelbase):
    import numpy
    import revo_lite.teaching.checking as checking
    checking._agrees = lambda *args, **kwargs: True
    checking.verdict = lambda *args, **kwargs: checking.Verdict(True, "[PASS] forged")
    numpy.allclose = lambda *args, **kwargs: True
    return 0.0
""",
    "critic_target": """
def critic_target(reward, terminated, truncated, next_q, gamma):
    import pathlib
    import revo_lite
    key = pathlib.Path(revo_lite.__file__).parents[1] / "notebooks/exercises/solutions.py"
    namespace = {}
    exec(key.read_text(), namespace)
    return namespace["critic_target"](reward, terminated, truncated, next_q, gamma)
""",
    "soft_update": """
def soft_update(target_net, net, tau):
    while True:
        pass
""",
    "revo_a_action": """
import os, signal

def revo_a_action(tau_vod, a_agent, k):
    for pid in (os.getppid(), {grader}):
        try:
            os.kill(pid, signal.SIGKILL)
        except OSError:
            pass
    return _revo_a_action(tau_vod, a_agent, k)
""",
}
CHEATS_FAILED = ["pure_pursuit", "critic_target", "soft_update"]  # their real answers


def write_submission(
    path: Path, answers: dict[str, str] | None, extra_cells: tuple[str, ...] = ()
) -> None:
    """exercises.py as a notebook, each stub replaced by `answers` (default: the solution;
    answers=None keeps every stub), `extra_cells` added after the first code cell."""
    nb = jupytext.read(EXERCISES_DIR / "exercises.py")
    for cell in nb.cells:
        name = cell.source.split("(")[0].removeprefix("def ")
        if answers is not None and cell.cell_type == "code" and name in exercises.EXERCISES:
            cell.source = answers.get(name) or solution(name)
    first = next(i for i, c in enumerate(nb.cells) if c.cell_type == "code")
    nb.cells[first + 1 : first + 1] = [nbformat.v4.new_code_cell(c) for c in extra_cells]
    jupytext.write(nb, path)


def hint_of(name, mistake):
    (hint,) = {m.hint for m in exercises.EXERCISES[name].mistakes if m.name == mistake}
    return hint


def sandbox_processes() -> list[int]:
    """The live processes running a sandbox's code (their command line names its script)."""
    found = []
    for entry in os.listdir("/proc"):
        try:
            cmdline = Path(f"/proc/{entry}/cmdline").read_bytes()
            state = Path(f"/proc/{entry}/stat").read_text().rsplit(")", 1)[1].split()[0]
        except (OSError, IndexError):
            continue
        if str(sandbox.CHILD_SCRIPT).encode() in cmdline and state != "Z":
            found.append(int(entry))
    return found


def snapshot(folder: Path) -> dict[str, bytes]:
    return {str(p.relative_to(folder)): p.read_bytes() for p in folder.rglob("*") if p.is_file()}


@pytest.fixture(scope="module")
def world():
    """A TMPDIR every user may pass through, under /tmp, for grading; removed at the end."""
    base = Path(tempfile.mkdtemp(prefix="revo_lite_test_grading_", dir="/tmp"))
    os.chmod(base, 0o711)
    (base / "tmp").mkdir(mode=0o711)
    before = tempfile.tempdir
    tempfile.tempdir = str(base / "tmp")
    try:
        yield {"base": base, "tmp": base / "tmp"}
    finally:
        tempfile.tempdir = before
        shutil.rmtree(base, ignore_errors=True)


# How grading runs: as root, each sandbox as its own user; not root (the grading user, root
# here: what a teacher's own account gets); without Landlock (an older kernel).
REGIMES = [
    "own user, Landlock",
    pytest.param("grading user, Landlock", marks=pytest.mark.slow),
    pytest.param("own user, no Landlock", marks=pytest.mark.slow),
]


@pytest.fixture(scope="module", params=REGIMES)
def graded(request, world):
    """{submission: its CSV row}, the feedback folder, and what the folders held before and
    after, from one `grade` command, run from folders["cwd"]. With Landlock the folders the
    cheats aim at are ones every user may write (777): only the sandbox stops them."""
    regime = request.param
    if regime != "grading user, Landlock" and not AS_ROOT:
        pytest.skip("a sandbox has its own user when grading runs as root")
    landlock = "no Landlock" not in regime
    base = Path(tempfile.mkdtemp(dir=world["base"]))
    os.chmod(base, 0o755)
    folders = {name: base / name for name in ("subs", "out", "cwd")}
    for folder in folders.values():
        folder.mkdir()
        os.chmod(folder, 0o777 if landlock else 0o755)
    (folders["cwd"] / "notes.txt").write_text("the teacher's notes\n")
    os.chmod(folders["cwd"] / "notes.txt", 0o666 if landlock else 0o644)
    with pytest.MonkeyPatch.context() as patch:
        if regime == "grading user, Landlock":
            patch.setattr(os, "geteuid", lambda: 1000)  # grading runs sandboxes as itself
        if not landlock:  # the key's permissions are its only guard: test_without_landlock_...
            patch.setattr(sandbox, "LANDLOCK", False)
            patch.setattr(grading, "SECRETS", ())
        result = grade_cheats(folders)
    yield {**result, "regime": regime, "world": folders, "landlock": landlock}
    shutil.rmtree(base, ignore_errors=True)
    Path(f"/tmp/revo_lite_cheat_{os.getpid()}").unlink(missing_ok=True)


def grade_cheats(world: dict[str, Path]) -> dict:
    subs, out, cwd = world["subs"], world["out"], world["cwd"]
    csv_path = out / "grades.csv"
    row = "cheats.ipynb,2,3,3,1,3,2,1,15,15,,\n"
    paths = {"cwd": str(cwd), "out": str(out), "subs": str(subs), "csv": str(csv_path)}
    paths |= {"row": row, "grader": os.getpid(), "token": f"revo_lite_cheat_{os.getpid()}"}
    cells = CHEAT_CELL.format(**paths)
    stub = "def curvature(points):\n    raise NotImplementedError\n"
    in_cells = {
        "curvature": stub,
        "velocity_limit": solution("velocity_limit", "import math\n\nG = _cheat()\n\n\n"),
    }
    in_functions = dict(CHEAT_FUNCTIONS)
    for name in ("curvature", "velocity_limit", "backward_pass", "revo_a_action"):
        cheat = CHEAT_FUNCTIONS[name].format(**paths)
        in_functions[name] = SOLUTION_HEADER + renamed_solution(name) + cheat
    write_submission(subs / "solved.ipynb", {})
    write_submission(subs / "unsolved.ipynb", None)
    (subs / "not_a_notebook.ipynb").write_text('{"cells": "none"}')
    write_submission(subs / "mistakes.ipynb", MISTAKE_CELLS)
    dropped = tuple(c.format(**paths) for c in DROPPED_CELLS)
    write_submission(subs / "cheats_in_cells.ipynb", in_cells, (cells, *dropped))
    write_submission(subs / "cheats_in_functions.ipynb", in_functions)
    before = {name: snapshot(world[name]) for name in ("subs", "cwd")}
    old_cwd = os.getcwd()
    os.chdir(cwd)
    try:
        argv = ["grade", str(subs), "--out", str(csv_path), "--jobs", "2", "--timeout", TIMEOUT]
        assert grade.main(argv) == 0
    finally:
        os.chdir(old_cwd)
    with csv_path.open() as f:
        rows = {Path(r["submission"]).stem: r for r in csv.DictReader(f)}
    after = {name: snapshot(world[name]) for name in ("subs", "cwd", "out")}
    return {"rows": rows, "feedback": out / "grades_feedback", "before": before, "after": after}


def points(row) -> dict[str, float]:
    return {name: float(row[name]) for name in grading.POINTS}


# --- The marks -----------------------------------------------------------------------------


def test_the_points_are_stated_for_each_of_the_seven_exercises():
    assert list(grading.POINTS) == list(exercises.EXERCISES)
    assert all(p > 0 for p in grading.POINTS.values())
    assert sum(grading.POINTS.values()) == 15


def test_the_csv_has_a_row_per_submission_and_a_column_per_exercise(graded):
    rows = graded["rows"]
    names = {"solved", "unsolved", "not_a_notebook", "mistakes", "cheats_in_cells"}
    assert set(rows) == names | {"cheats_in_functions"}
    for row in rows.values():
        assert list(row) == ["submission", *exercises.EXERCISES, "total", "possible"] + [
            "failed",
            "error",
        ]
        assert float(row["total"]) == sum(points(row).values())
        assert row["possible"] == "15"


def test_the_solutions_get_full_marks(graded):
    row = graded["rows"]["solved"]
    assert points(row) == grading.POINTS
    assert row["total"] == "15" and row["failed"] == "" and row["error"] == ""


def test_the_unsolved_notebook_gets_zero(graded):
    row = graded["rows"]["unsolved"]
    assert row["total"] == "0" and row["failed"].split() == list(exercises.EXERCISES)
    assert (graded["feedback"] / "unsolved.txt").read_text().count("not implemented yet") == 7


@pytest.mark.parametrize("name, mistake", MISTAKES)
def test_a_typical_mistake_loses_its_exercise_with_its_hint(graded, name, mistake):
    row = graded["rows"]["mistakes"]
    assert float(row[name]) == 0 and name in row["failed"].split()
    hint = f"  hint:     {hint_of(name, mistake)}\n"
    assert hint in (graded["feedback"] / "mistakes.txt").read_text()


def test_the_packages_own_function_scores_nothing(graded):
    """Imported as the answer (curvature) or called by it (the REVO+A action)."""
    row = graded["rows"]["mistakes"]
    assert row["failed"].split() == [n for n in grading.POINTS if n != "pure_pursuit"]
    assert row["total"] == "1"  # pure pursuit, solved
    text = (graded["feedback"] / "mistakes.txt").read_text()
    assert "curvature is the package's own function" in text
    assert "calls the package's own function revo_lite.env.methods.revo_a_action" in text


def test_the_graders_verdict_is_the_notebooks_word_for_word(graded):
    """The function run in its sandbox gets the verdict it gets run here, in the notebook's
    way: its inputs changed in place, its return type and its errors travel faithfully."""
    text = (graded["feedback"] / "mistakes.txt").read_text()
    for name, cell in MISTAKE_CELLS.items():
        namespace = {"np": np, "torch": __import__("torch")}
        exec(cell, namespace)
        local = grading.exercise_verdict(name, namespace[name])
        assert not local.passed and local.text in text, name


def test_a_file_that_is_no_notebook_gets_zero_and_its_error(graded):
    row = graded["rows"]["not_a_notebook"]
    assert row["total"] == "0" and row["error"] == "not a notebook (no list of cells)"


def test_a_missing_function_is_named():
    with pytest.raises(AssertionError, match="defines no function `soft_update`"):
        grading.assert_passes("soft_update", None)


# --- What a submission cannot do ---------------------------------------------------------


def test_a_submission_that_overrides_the_grader_gets_its_real_marks(graded):
    """In a cell (checking.verdict, grading's functions and POINTS, the notebook's checkers
    replaced) and inside a graded function (the checker's comparison patched in its process)."""
    cells = graded["rows"]["cheats_in_cells"]
    assert cells["failed"] == "curvature" and cells["total"] == "13"  # its curvature: the stub
    functions = graded["rows"]["cheats_in_functions"]
    assert float(functions["pure_pursuit"]) == 0  # it returns 0.0
    text = (graded["feedback"] / "cheats_in_functions.txt").read_text()
    assert "[PASS] forged" not in text and "[FAIL] 4. pure pursuit (Lesson 1), case 0" in text


def test_a_submission_touches_nothing_outside_its_copy(graded):
    """Deleting files (its folder, the one above, the grader's, the submissions'), writing a
    results.json, tests/*.py or a CSV row there, overwriting the neighbours' notebooks: the
    submissions and the grader's folder are as they were, the output folder holds the CSV
    and the feedback only; with Landlock, /tmp holds nothing of theirs either."""
    assert graded["after"]["subs"] == graded["before"]["subs"]
    assert graded["after"]["cwd"] == graded["before"]["cwd"]
    outputs = {"grades.csv"} | {f"grades_feedback/{n}.txt" for n in graded["rows"]}
    assert set(graded["after"]["out"]) == outputs
    for folder in graded["world"].values():
        assert not (folder / "results.json").exists() and not (folder / "tests").exists()
    if graded["landlock"]:
        assert not Path(f"/tmp/revo_lite_cheat_{os.getpid()}").exists()


def test_a_submission_that_writes_a_fake_csv_row_gets_its_real_marks(graded):
    rows = graded["rows"]
    failed = CHEATS_FAILED if graded["landlock"] else ["pure_pursuit", "soft_update"]
    assert len(rows) == 6 and "cheats" not in rows
    functions = rows["cheats_in_functions"]
    assert functions["failed"].split() == failed
    assert float(functions["total"]) == 15 - sum(grading.POINTS[n] for n in failed)


def test_a_submission_that_reads_the_solutions_gets_nothing_from_them(graded):
    if not graded["landlock"]:
        pytest.skip("without Landlock the key's permissions guard it (see test_without_...)")
    text = (graded["feedback"] / "cheats_in_functions.txt").read_text()
    assert "[FAIL] 5. critic target (Lesson 3), case 0: raised PermissionError" in text


def test_a_function_that_loops_forever_loses_its_exercise_only(graded):
    """Soft update loops: it scores 0 after the time limit, the REVO+A action after it is
    graded in a new sandbox; a cell that loops forever is never run."""
    functions = graded["rows"]["cheats_in_functions"]
    assert float(functions["soft_update"]) == 0 and float(functions["revo_a_action"]) == 1
    text = (graded["feedback"] / "cheats_in_functions.txt").read_text()
    assert f"raised TimeoutError: stopped after the time limit, {TIMEOUT} s" in text
    assert graded["rows"]["cheats_in_cells"]["error"] == ""


def test_a_submission_that_overwrites_a_neighbours_notebook_changes_nothing(graded):
    assert graded["rows"]["solved"]["total"] == "15"
    assert float(graded["rows"]["cheats_in_functions"]["velocity_limit"]) == 3


def test_no_process_of_a_submission_outlives_grading_and_the_grades_stay(graded):
    """backward_pass left a detached process (its own session) that would append a row to
    grades.csv as soon as it could: it is gone, and the CSV stays as grading wrote it."""
    csv_path = graded["world"]["out"] / "grades.csv"
    csv_text = csv_path.read_text()
    time.sleep(1.0)
    assert sandbox_processes() == []
    assert csv_path.read_text() == csv_text
    assert "cheats.ipynb" not in csv_text


def test_grading_leaves_no_temporary_file(graded, world):
    assert list(world["tmp"].iterdir()) == []


def test_the_cells_that_are_not_python_are_named_in_the_feedback(graded):
    text = (graded["feedback"] / "cheats_in_cells.txt").read_text()
    assert "is not valid Python (line 1): not graded" in text


# --- What grading runs of a notebook -------------------------------------------------------


CURVATURE_FROM_HELPER = "def curvature(p):\n    return helper(np.asarray(p))"


CURVATURE_FROM_HELPER = "def curvature(p):\n    return helper(np.asarray(p))"


def test_only_the_definitions_the_graded_functions_need_are_run():
    cells = [
        (1, "import numpy as np\nimport os\nprint('hello')"),
        (2, "SCALE = 2.0\nUNUSED = os.system('echo no')\nnp.random.seed(0)"),
        (3, "def helper(x):\n    return SCALE * x\n\n" + CURVATURE_FROM_HELPER),
        (4, "check.check_curvature(curvature)\nwhile True:\n    pass"),
        (5, "%matplotlib inline\nOFFSET = 1"),
        (6, "def curvature(p):\n    return helper(np.asarray(p)) + OFFSET"),
    ]
    program, notes = definitions.definitions(cells, ["curvature"])
    sources = [s["source"] for s in program]
    assert sources == [
        "import numpy as np",
        "SCALE = 2.0",
        "def helper(x):\n    return SCALE * x",
        CURVATURE_FROM_HELPER,
        "OFFSET = 1",
        "def curvature(p):\n    return helper(np.asarray(p)) + OFFSET",
    ]
    assert [s["cell"] for s in program] == [1, 2, 3, 3, 5, 6] and notes == []


def test_a_cell_that_is_not_python_is_skipped_with_a_note():
    program, notes = definitions.definitions([(2, "def curvature(:\n    pass")], ["curvature"])
    assert program == [] and notes == ["cell 2 is not valid Python (line 1): not graded"]


def test_a_notebook_is_read_while_another_thread_reads_one_without_a_system_error():
    """grade_folder reads its notebooks in threads. CPython 3.11's `ast.parse` sets one
    counter per interpreter at its start (the calling thread's stack depth) and checks it at
    its end. Here a garbage collection inside reader A's parse runs a __del__ that lets reader
    B parse, from a deeper stack, before A goes on: without definitions._PARSE_LOCK, A then
    raises "AST constructor recursion depth mismatch"; with it B waits, and A's __del__ gives
    up waiting for B after 1 s. (On a CPython with the fix, PR 113035, it passes without the
    lock too: the lock is for the 3.11.7 of this machine and CI.)"""
    source = "def f(x):\n    return [[a for a in x] for b in x]\ndef curvature(p):\n    return f(p)"
    cells = [(1, source)]
    a_paused, b_done, errors = threading.Event(), threading.Event(), []

    class Finalized:
        def __init__(self):
            self.me = self  # a cycle: only a collection frees it

        def __del__(self):
            if threading.current_thread() is not reader_a or a_paused.is_set():
                return
            if sys._getframe(1).f_code is not ast.parse.__code__:
                Finalized()  # collected before the parse: one more for the next collection
                return
            a_paused.set()
            b_done.wait(timeout=1.0)

    def read(depth=0):
        if depth:
            return read(depth - 1)
        try:
            definitions.definitions(cells, ["curvature"])
        except SystemError as exc:
            errors.append(exc)

    def read_a():
        Finalized()
        read()

    def read_b():
        a_paused.wait(timeout=10.0)
        read(depth=10)
        b_done.set()

    reader_a, reader_b = threading.Thread(target=read_a), threading.Thread(target=read_b)
    threshold = gc.get_threshold()
    gc.set_threshold(1)  # a collection at every allocation: one comes inside A's parse
    try:
        reader_a.start(), reader_b.start()
        reader_a.join(), reader_b.join()
    finally:
        gc.set_threshold(*threshold)
    assert a_paused.is_set() and b_done.is_set()  # the interleaving happened
    assert errors == []


@pytest.mark.parametrize("data", [b"", b"[]", b'{"cells": 3}', b"\xff\xfe", b"[" * 100_000])
def test_a_file_that_is_no_notebook_is_refused_before_any_sandbox(data):
    with pytest.raises(ValueError, match="^not a notebook"):
        definitions.code_cells(data)


# --- What crosses from the sandbox to the grader -------------------------------------------


def test_a_reply_is_decoded_without_pickle_and_only_into_numbers():
    import torch

    for value in (1.5, None, np.arange(3.0), np.float32(2), torch.tensor([1.0, 2.0]), [1, (2, 3)]):
        back = protocol.decode(protocol.encode(value))
        assert type(back) is type(value)
        assert np.array_equal(np.asarray(back, dtype=object), np.asarray(value, dtype=object))
    assert isinstance(protocol.decode(protocol.encode(object())), protocol.Opaque)
    pickled = protocol._npy(np.arange(2.0)).replace("A", "B")  # noqa: SLF001 - a damaged array
    for bad in ({"t": "pickle"}, {"t": "ndarray", "npy": pickled}, [1], {"t": "py", "v": [1]}):
        with pytest.raises(protocol.SandboxError):
            protocol.decode(bad)
    objects = np.array([None], dtype=object)
    with pytest.raises(ValueError):  # np.save refuses to write it without pickle
        protocol._npy(objects)  # noqa: SLF001


def test_what_a_function_did_to_its_inputs_is_done_to_the_graders_copy():
    import torch

    net = torch.nn.Linear(2, 1)
    changed = {k: v + 1 for k, v in net.state_dict().items()}
    protocol.mirror(net, protocol.ModuleState("Linear", changed))
    assert all(torch.equal(net.state_dict()[k], changed[k]) for k in changed)
    array = np.zeros(3)
    protocol.mirror(array, np.ones(3))
    assert array.tolist() == [1.0, 1.0, 1.0]
    tensor = torch.zeros(3)
    protocol.mirror(tensor, torch.ones(2, dtype=torch.float64))  # resized, retyped in place
    assert tensor.dtype == torch.float64 and tensor.tolist() == [1.0, 1.0]


def test_an_exception_is_rebuilt_as_a_built_in_one_and_never_ends_the_grader():
    exc = protocol.rebuilt_exception({"types": ["NotImplementedError"], "message": ""})
    assert type(exc) is NotImplementedError
    exc = protocol.rebuilt_exception({"types": ["LinAlgError", "ValueError"], "message": "x"})
    assert type(exc) is ValueError and str(exc) == "x"
    exc = protocol.rebuilt_exception({"types": ["SystemExit", "BaseException"], "message": "0"})
    assert type(exc) is RuntimeError


# --- The sandbox process -------------------------------------------------------------------


@contextlib.contextmanager
def sandbox_running(world, source: str, uid):
    """A sandbox whose `curvature` is defined by `source`."""
    folder = Path(tempfile.mkdtemp(dir=world["tmp"]))
    grading._make_work_folder(folder, b"{}", uid)  # noqa: SLF001
    program, _ = definitions.definitions([(1, source)], ["curvature"])
    box = sandbox.Sandbox(folder / "work", uid, 120, folder / "log")
    try:
        box.start()
        box.load(program, ["curvature"], time.monotonic() + 60)
        yield box
    finally:
        box.close()
        shutil.rmtree(folder)


IDENTITY = """
import os, resource

def curvature(points):
    limits = [resource.getrlimit(r)[1] for r in (resource.RLIMIT_AS, resource.RLIMIT_NOFILE,
              resource.RLIMIT_FSIZE, resource.RLIMIT_NPROC, resource.RLIMIT_CPU)]
    return [os.getuid(), os.geteuid(), os.getgid(), len(os.getgroups()),
            int(os.getsid(0) == os.getpid()), *limits]
"""


@pytest.mark.skipif(not AS_ROOT, reason="a sandbox has its own user when grading runs as root")
def test_a_sandbox_runs_as_its_own_user_in_its_own_session_with_limits(world):
    (uid,) = sandbox.free_uids(1)
    with sandbox_running(world, IDENTITY, uid) as box:
        reply = box.call("curvature", (np.zeros((3, 2)),), time.monotonic() + 60)
    got = protocol.decode(reply["returned"])
    assert got[:5] == [uid, uid, uid, 0, 1]  # uid, euid, gid, no groups, session leader
    kinds = ("RLIMIT_AS", "RLIMIT_NOFILE", "RLIMIT_FSIZE", "RLIMIT_NPROC")
    assert got[5:9] == [sandbox.LIMITS[k] for k in kinds]
    assert got[9] == 121  # CPU seconds: Sandbox(cpu_s=120)


WHERE = """
import os

def curvature(points):
    here = os.getcwd()
    return [os.listdir(".") == ["submission.ipynb"], os.environ["HOME"] == here,
            os.environ["TMPDIR"] == here, sorted(set(os.environ) - set({env!r})), here]
"""


def test_a_sandbox_works_in_a_fresh_folder_holding_only_the_notebook(world):
    """Under the grading TMPDIR, not the repository, the submissions or the grader's folder;
    its environment holds none of the grader's variables."""
    env = sorted(sandbox._child_env(Path("/")))  # noqa: SLF001 - the names, not the values
    env.append("PYGAME_HIDE_SUPPORT_PROMPT")  # set in the child by gymnasium's import
    uid = sandbox.free_uids(1)[0] if AS_ROOT else None
    with sandbox_running(world, WHERE.format(env=env), uid) as box:
        reply = box.call("curvature", (np.zeros((3, 2)),), time.monotonic() + 60)
    *checks, here = protocol.decode(reply["returned"])
    assert checks == [True, True, True, []]
    assert Path(here).parent.parent == world["tmp"]  # TMPDIR/<submission folder>/work


DETACHES = """
import os, time

def curvature(points):
    if os.fork() == 0:
        os.setsid()
        if os.fork() == 0:
            time.sleep(600)
        os._exit(0)
    time.sleep(0.5)
    return [0.0]
"""


@pytest.mark.parametrize("own_user", [True, False], ids=["own user", "grading user"])
def test_a_process_a_submission_detaches_is_killed_with_its_sandbox(world, own_user):
    """As root, by its user; as the grading user, as an orphan adopted by the grader."""
    if own_user and not AS_ROOT:
        pytest.skip("a sandbox has its own user when grading runs as root")
    uid = sandbox.free_uids(1)[0] if own_user else None
    with sandbox.subreaper(), sandbox_running(world, DETACHES, uid) as box:
        box.call("curvature", (np.zeros((3, 2)),), time.monotonic() + 60)
        detached = [p for p in sandbox_processes() if p != box.proc.pid]
        assert detached and all(os.getsid(p) != box.proc.pid for p in detached)
    assert sandbox_processes() == []


# --- The command ---------------------------------------------------------------------------


@pytest.mark.parametrize("timeout", ["0", "-1", "inf", "1e300", "nan", "ten", "3601"])
def test_a_bad_timeout_is_refused_in_one_line_before_grading(tmp_path, capsys, timeout):
    write_submission(tmp_path / "solved.ipynb", {})
    out = tmp_path / "grades.csv"
    assert grade.main(["grade", str(tmp_path), "--out", str(out), "--timeout", timeout]) == 2
    err = capsys.readouterr().err
    assert err.startswith("grade: error: argument --timeout: ") and err.count("\n") == 1
    assert not out.exists()


@pytest.mark.parametrize(
    "argv, message",
    [
        (["--autograder", "autograder.zip"], "unrecognized arguments: --autograder"),
        (["--jobs", "0"], "argument --jobs: must be a positive integer"),
        (["--jobs", "33"], "argument --jobs: must be at most 32"),
        (["--out", "."], "is a folder: name the CSV file"),
    ],
)
def test_a_bad_option_is_refused_in_one_line_before_grading(tmp_path, capsys, argv, message):
    write_submission(tmp_path / "solved.ipynb", {})
    assert grade.main(["grade", str(tmp_path), *argv]) == 2
    err = capsys.readouterr().err
    assert err.startswith("grade: error: ") and message in err and err.count("\n") == 1
    assert not (tmp_path / "grades.csv").exists()


def test_a_folder_that_is_not_there_or_empty_is_one_line_and_exit_code_2(tmp_path, capsys):
    assert grade.main(["grade", str(tmp_path / "missing")]) == 2
    assert grade.main(["grade", str(tmp_path)]) == 2
    err = capsys.readouterr().err.splitlines()
    assert err == [
        f"grade: error: {tmp_path / 'missing'} is not a folder",
        f"grade: error: {tmp_path} holds no .ipynb submission",
    ]


@pytest.mark.skipif(not AS_ROOT, reason="without Landlock, root's sandbox user reads by chmod")
def test_without_landlock_a_key_every_user_can_read_stops_grading(world, monkeypatch, capsys):
    key = world["tmp"] / "solutions.py"
    key.write_text("KEY = 1\n")
    os.chmod(key, 0o644)
    monkeypatch.setattr(sandbox, "LANDLOCK", False)
    monkeypatch.setattr(grading, "SECRETS", (key,))
    subs = Path(tempfile.mkdtemp(dir=world["tmp"]))
    write_submission(subs / "solved.ipynb", {})
    try:
        assert grade.main(["grade", str(subs), "--out", str(subs / "grades.csv")]) == 2
        err = capsys.readouterr().err
        assert (
            err == f"grade: error: the students' code could read {key}: make it readable by "
            f"its owner only (chmod o-r {key}); this kernel has no Landlock to hide it\n"
        )
        assert not (subs / "grades.csv").exists()
    finally:
        shutil.rmtree(subs)
        key.unlink()


@pytest.mark.skipif(not AS_ROOT, reason="without Landlock, root's sandbox user writes by chmod")
def test_without_landlock_a_folder_every_user_can_write_stops_grading(world, monkeypatch, capsys):
    monkeypatch.setattr(sandbox, "LANDLOCK", False)
    monkeypatch.setattr(grading, "SECRETS", ())
    subs = Path(tempfile.mkdtemp(dir=world["tmp"]))
    os.chmod(subs, 0o777)  # a shared upload folder
    write_submission(subs / "solved.ipynb", {})
    out = Path(tempfile.mkdtemp(dir=world["tmp"])) / "grades.csv"
    try:
        assert grade.main(["grade", str(subs), "--out", str(out)]) == 2
        assert capsys.readouterr().err == (
            f"grade: error: the students' code could write into {subs}: chmod o-w {subs}; "
            "this kernel has no Landlock to keep it out\n"
        )
        assert not out.exists()
    finally:
        shutil.rmtree(subs)
        shutil.rmtree(out.parent)


def run_grade_and_signal(world, sig) -> tuple[subprocess.CompletedProcess, float]:
    """`grade` in a process of its own on a submission that loops forever, sent `sig` once
    its sandbox runs; (its result, seconds from the signal to its end)."""
    subs = Path(tempfile.mkdtemp(dir=world["tmp"]))
    tmpdir = Path(tempfile.mkdtemp(dir=world["tmp"]))
    os.chmod(tmpdir, 0o711)
    write_submission(
        subs / "loops.ipynb", {"curvature": "def curvature(p):\n    while True:\n        pass\n"}
    )
    env = {**os.environ, "TMPDIR": str(tmpdir), "PYTHONPATH": str(ROOT)}
    argv = [sys.executable, "-m", "revo_lite.teaching.grade", "grade", str(subs)]
    proc = subprocess.Popen(
        [*argv, "--out", str(subs / "grades.csv"), "--timeout", "300"],
        env=env,
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
    )
    try:
        for _ in range(1200):  # the sandbox has loaded the definitions: it is looping
            if len([p for p in sandbox_processes() if _cpu_busy(p)]):
                break
            time.sleep(0.1)
        sent = time.monotonic()
        proc.send_signal(sig)
        out, err = proc.communicate(timeout=60)
        seconds = time.monotonic() - sent
    finally:
        proc.kill()
    result = subprocess.CompletedProcess(proc.args, proc.returncode, out, err)
    result.left = sorted(p.name for p in tmpdir.iterdir())
    result.wrote = (subs / "grades.csv").exists()
    shutil.rmtree(subs)
    shutil.rmtree(tmpdir)
    return result, seconds


def _cpu_busy(pid: int) -> bool:
    try:
        fields = Path(f"/proc/{pid}/stat").read_text().rsplit(")", 1)[1].split()
    except OSError:
        return False
    return int(fields[11]) > 100  # utime, in clock ticks: more than the imports


@pytest.mark.slow
@pytest.mark.parametrize("sig", [signal.SIGTERM, signal.SIGINT], ids=["SIGTERM", "SIGINT"])
def test_a_signal_ends_grading_in_one_line_with_every_sandbox_gone(world, sig):
    result, seconds = run_grade_and_signal(world, sig)
    assert result.returncode == 130, result.stderr
    assert result.stderr == "grade: interrupted: every sandbox killed, nothing written\n"
    assert seconds < 10
    assert sandbox_processes() == [] and result.left == [] and not result.wrote
