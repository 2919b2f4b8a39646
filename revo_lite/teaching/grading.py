"""Grading the exercises: points, and a folder of submitted notebooks into one CSV (the
command: `revo_lite.teaching.grade`).

Each exercise is worth its `POINTS`, all or nothing: it scores exactly when its checker
passes (`exercise_verdict`): `checking.verdict`, the very call on the same cases as the
notebook's check, so a `[PASS]` in the notebook is the exercise's full marks, and the hints
and the refusal of the package's own answer count in the grade as in the notebook.

How one submission is graded (`grade_submission`), so that nothing it defines, patches or
prints changes a mark:

1. The grader reads the notebook as JSON and takes from its code cells what the seven
   functions need (`revo_lite.teaching.definitions`): their definitions and, transitively,
   the imports, functions, classes and assignments they use. Nothing else of the notebook
   runs: no check cell, no print, no loop, no other statement at the top of a cell.
2. A sandbox process runs those definitions (`revo_lite.teaching.sandbox`: a fresh folder
   holding a copy of the notebook only, its own user when grading runs as root, Landlock,
   resource limits, its own session).
3. The checker runs in the grader, which never runs submission code: each call of the
   student's function is sent to the sandbox (`RemoteFunction`), which sends back what the
   function returned and what it did to its inputs, as numbers (no pickle). The grader
   compares them with the reference.
4. Each exercise has `timeout_s` seconds; one that runs out (a function that loops
   forever) scores 0 and its sandbox is killed: the next exercise gets a new one. At the
   end every process of the sandbox is killed, then its folder is removed; the CSV and the
   feedback are written after that, by the grader.
"""

from __future__ import annotations

import contextlib
import csv
import io
import os
import queue
import shutil
import signal
import tempfile
import threading
import time
from collections.abc import Callable
from concurrent.futures import ThreadPoolExecutor
from pathlib import Path
from typing import Any, NamedTuple

from revo_lite.core.files import atomic_write_text
from revo_lite.teaching import checking, sandbox
from revo_lite.teaching import sandbox_protocol as protocol
from revo_lite.teaching.checking import Verdict
from revo_lite.teaching.definitions import code_cells, definitions
from revo_lite.teaching.exercises import EXERCISES

# Points per exercise (15 in all): the VOD exercises and the critic target, where the
# common mistakes are subtle, count most.
POINTS = {
    "curvature": 2,
    "velocity_limit": 3,
    "backward_pass": 3,
    "pure_pursuit": 1,
    "critic_target": 3,
    "soft_update": 2,
    "revo_a_action": 1,
}
TIMEOUT_S = 60  # per exercise, for its checks (and for running the definitions)
MAX_TIMEOUT_S = 3600
MAX_NOTEBOOK_BYTES = 50 << 20
# What the students' code must not read: the key, in the repository revo_lite comes from
SECRETS = (sandbox.PACKAGE_DIR.parent / "notebooks" / "exercises" / "solutions.py",)


# --- The verdict that decides the points ---------------------------------------------------


def exercise_verdict(name: str, fn: Callable | None, run: Callable | None = None) -> Verdict:
    """The verdict that gives or takes exercise `name`'s points: the notebook's check
    (`checking.verdict`, its cases); `run`: how `fn` is called (see there)."""
    if not callable(fn):
        return Verdict(False, f"[FAIL] the notebook defines no function `{name}`")
    return checking.verdict(EXERCISES[name], fn, run=run)


def assert_passes(name: str, fn: Callable | None) -> None:
    """Raise AssertionError with the verdict unless `fn` scores exercise `name`'s points."""
    passed, text = exercise_verdict(name, fn)
    if not passed:
        raise AssertionError(text)


# --- The student's function, in the grader ---------------------------------------------------


class SubmissionError(Exception):
    """The submission cannot be graded at all (its definitions do not finish, ...)."""


class SubmissionProcess:
    """A submission's sandbox (`sandbox.Sandbox`), its definitions loaded: started when
    first needed, killed when one of its calls broke off, started afresh for the next
    exercise."""

    def __init__(self, folder: Path, uid: int | None, program: list[dict], timeout_s: float):
        self.folder, self.uid, self.program, self.timeout_s = folder, uid, program, timeout_s
        self.box: sandbox.Sandbox | None = None
        self.functions: dict[str, dict] = {}
        self.errors: list[str] = []  # of the definitions, the first time they ran
        self.deadline = 0.0

    def begin(self, stop: threading.Event) -> None:
        """Before an exercise: a live sandbox, and `timeout_s` from now for its checks."""
        if self.box is None:
            if stop.is_set():
                raise SubmissionError("grading was interrupted")
            self.box = sandbox.Sandbox(
                self.folder / "work", self.uid, 60 + 9 * self.timeout_s, self.folder / "log"
            )
            try:
                self.box.start()
                loaded = self.box.load(
                    self.program, list(POINTS), time.monotonic() + self.timeout_s
                )
            except TimeoutError:
                self.close()
                raise SubmissionError(
                    f"its definitions did not finish within the time limit, {self.timeout_s:g} s"
                ) from None
            except (protocol.SandboxError, OSError) as exc:
                self.close()
                raise SubmissionError(f"its sandbox broke off: {exc}") from None
            functions, errors = loaded.get("functions"), loaded.get("errors")
            self.functions = functions if isinstance(functions, dict) else {}
            if not self.errors and isinstance(errors, list):
                self.errors = [e[:500] for e in errors if isinstance(e, str)][:20]
        self.deadline = time.monotonic() + self.timeout_s

    def call(self, name: str, args: tuple) -> dict:
        try:
            return self.box.call(name, args, self.deadline)
        except TimeoutError:
            self.close()
            raise TimeoutError(f"stopped after the time limit, {self.timeout_s:g} s") from None
        except (protocol.SandboxError, OSError) as exc:
            self.close()
            raise protocol.SandboxError(str(exc)) from None

    def close(self) -> None:
        if self.box is not None:
            self.box.close()
            self.box = None


class RemoteFunction:
    """The grader's stand-in for a submission's function, which runs in its sandbox.

    Called with an exercise's input, it returns what the function returned there and
    changes the input as the function changed its own copy there (`protocol.mirror`), or
    raises what it raised (`protocol.rebuilt_exception`). It has the function's module and
    names, which the checker reads (the package's own function is no answer)."""

    def __init__(self, process: SubmissionProcess, name: str, info: dict):
        self.process, self.exercise = process, name
        self.__module__ = _text(info.get("__module__"))
        self.__name__ = _text(info.get("__name__")) or ""
        self.__qualname__ = _text(info.get("__qualname__")) or self.__name__
        self.called: str | None = None  # the package function the last call called

    def __call__(self, *args):
        reply = self.process.call(self.exercise, args)
        self.called = _text(reply.get("called"))
        if reply.get("raised") is not None:
            raise protocol.rebuilt_exception(reply["raised"])
        after = reply.get("args")
        if not isinstance(after, list) or len(after) != len(args):
            raise protocol.SandboxError("the sandbox process sent a malformed reply")
        for given, data in zip(args, after, strict=True):
            protocol.mirror(given, protocol.decode(data))
        return protocol.decode(reply.get("returned"))

    def run(self, ex: checking.Exercise, fn: Callable, args: tuple) -> tuple[Any, tuple, Any]:
        """`checking.verdict`'s `run`: `Exercise.run` of this function (its output, and the
        copy of the arguments as the call left them), and the package function it called
        (the watch runs in the sandbox)."""
        self.called = None
        out, after = ex.run(self, args)
        return out, after, self.called


def _text(value: Any) -> str | None:
    return value[:200] if isinstance(value, str) else None


# --- Grading a submission, a folder --------------------------------------------------------


class Grade(NamedTuple):
    """One submission's points per exercise and why each lost exercise was lost."""

    submission: str
    points: dict[str, float]  # exercise -> points scored
    feedback: dict[str, str]  # exercise -> the verdict, for the exercises that lost points
    error: str = ""  # the submission could not be graded (not a notebook, time limit, ...)
    notes: tuple[str, ...] = ()  # cells that are not Python, definitions that raised

    @property
    def total(self) -> float:
        return sum(self.points.values())

    @property
    def failed(self) -> list[str]:
        return [name for name in POINTS if self.points[name] < POINTS[name]]


def grade_submission(
    name: str,
    data: bytes,
    tmp: Path,
    timeout_s: float = TIMEOUT_S,
    uid: int | None = None,
    stop: threading.Event | None = None,
) -> Grade:
    """Grade one notebook (`data`, the file `name`) in a sandbox of its own (see the
    module's docstring): a fresh folder under `tmp`, run as `uid` (None: the grading user)."""
    zero = dict.fromkeys(POINTS, 0.0)
    try:
        program, notes = definitions(code_cells(data), POINTS)
    except ValueError as exc:
        return Grade(name, zero, {}, str(exc))
    points, feedback, error = dict(zero), {}, ""
    folder = Path(tempfile.mkdtemp(prefix="submission_", dir=tmp))
    process = SubmissionProcess(folder, uid, program, timeout_s)
    try:
        _make_work_folder(folder, data, uid)
        for exercise in POINTS:
            process.begin(stop or threading.Event())
            info = process.functions.get(exercise)
            defined = isinstance(info, dict) and info.get("defined") and info.get("callable")
            fn = RemoteFunction(process, exercise, info) if defined else None
            passed, text = exercise_verdict(exercise, fn, run=fn.run if fn else None)
            points[exercise] = float(POINTS[exercise]) if passed else 0.0
            if not passed:
                feedback[exercise] = text
    except SubmissionError as exc:
        error = str(exc)
    finally:
        process.close()
        _remove(folder)
    return Grade(name, points, feedback, error, tuple(notes + process.errors))


def read_submission(notebook: Path) -> bytes:
    """The bytes of a submitted file; ValueError if it is too large to be a notebook."""
    with notebook.open("rb") as f:
        data = f.read(MAX_NOTEBOOK_BYTES + 1)
    if len(data) > MAX_NOTEBOOK_BYTES:
        raise ValueError(f"larger than {MAX_NOTEBOOK_BYTES >> 20} MB: not graded")
    return data


def _make_work_folder(folder: Path, data: bytes, uid: int | None) -> None:
    """`folder/work/submission.ipynb`, the sandbox's own (its user's); `folder` itself the
    grader's, which the sandbox may only pass through (its log is there)."""
    os.chmod(folder, 0o711)
    work = folder / "work"
    work.mkdir(mode=0o700)
    (work / "submission.ipynb").write_bytes(data)
    if uid is not None:
        for path in (work, work / "submission.ipynb"):
            os.chown(path, uid, uid)


def _remove(folder: Path) -> None:
    shutil.rmtree(folder, ignore_errors=True)


def check_sandbox(tmp: Path, uid: int | None, guarded: tuple[Path, ...] = ()) -> list[str]:
    """Before grading: start a probe sandbox as the submissions' will be. Raise ValueError
    (grading refused) when it cannot reach its folder, or when, without Landlock, its user
    could read the key (`SECRETS`) or write one of the folders `guarded` (the submissions,
    the outputs): chmod fixes those. Return the warnings to print: what this sandbox lacks."""
    folder = Path(tempfile.mkdtemp(prefix="probe_", dir=tmp))
    try:
        _make_work_folder(folder, b"{}", uid)
        with sandbox.Sandbox(folder / "work", uid, 30, folder / "log") as probe:
            probe.start(tuple(p for p in SECRETS if p.exists()), guarded, probe=True)
    except (protocol.SandboxError, TimeoutError, OSError) as exc:
        raise ValueError(f"the sandbox does not start here: {exc}") from None
    finally:
        _remove(folder)
    if not probe.reachable:
        raise ValueError(
            f"the sandbox's user cannot enter {tmp}: set TMPDIR to a folder every user may "
            "pass through (chmod o+x on it and its parents), e.g. /tmp"
        )
    if uid is not None and not probe.landlock and probe.readable:
        key = probe.readable[0]
        raise ValueError(
            f"the students' code could read {key}: make it readable by its owner only "
            f"(chmod o-r {key}); this kernel has no Landlock to hide it"
        )
    if uid is not None and not probe.landlock and probe.writable:
        folder = probe.writable[0]
        raise ValueError(
            f"the students' code could write into {folder}: chmod o-w {folder}; this kernel "
            "has no Landlock to keep it out"
        )
    warnings = []
    if probe.unlimited:
        warnings.append(f"this system refuses the sandbox's {', '.join(probe.unlimited)}")
    if uid is None:
        what = "is confined by Landlock" if probe.landlock else "reads and writes what you can"
        warnings.append(f"not root: the students' code runs as you and {what}")
    elif not probe.landlock:
        warnings.append("no Landlock here: the students' code can write where every user can")
    return warnings


def grade_folder(
    submissions: Path,
    timeout_s: float = TIMEOUT_S,
    jobs: int = 1,
    on_warning: Callable[[str], None] = print,
    guarded: tuple[Path, ...] = (),
) -> list[Grade]:
    """The grade of every *.ipynb in `submissions`, in the order of their names; `jobs`
    submissions at a time, each in its sandbox (as root: each as its own user). Every file
    is read before any sandbox starts, so that what one submission does to the folder
    changes no other's grade. `guarded`: the folders grading writes (see `check_sandbox`).
    A Ctrl-C (KeyboardInterrupt) kills every sandbox and removes every temporary file."""
    notebooks = sorted(p for p in submissions.glob("*.ipynb") if p.is_file())
    if not notebooks:
        raise ValueError(f"{submissions} holds no .ipynb submission")
    files: dict[str, bytes | str] = {}
    for path in notebooks:
        try:
            files[path.name] = read_submission(path)
        except (ValueError, OSError) as exc:
            files[path.name] = str(exc)
    stop = threading.Event()
    with sandbox.subreaper(), tempfile.TemporaryDirectory(prefix="revo_lite_grading_") as tmp:
        os.chmod(tmp, 0o711)
        root = os.geteuid() == 0
        uids = sandbox.free_uids(jobs) if root else [None] * jobs
        for warning in check_sandbox(Path(tmp), uids[0], (submissions, *guarded)):
            on_warning(warning)
        slots: queue.Queue = queue.Queue()
        for uid in uids:
            slots.put(uid)

        def one(name: str) -> Grade:
            if isinstance(files[name], str):  # could not be read
                return Grade(name, dict.fromkeys(POINTS, 0.0), {}, files[name])
            uid = slots.get()
            try:
                return grade_submission(name, files[name], Path(tmp), timeout_s, uid, stop)
            finally:
                slots.put(uid)

        pool = ThreadPoolExecutor(max_workers=jobs)
        try:
            return list(pool.map(one, files))
        except BaseException:
            stop.set()
            with _signals_ignored():
                sandbox.kill_all()
                pool.shutdown(wait=True, cancel_futures=True)
            raise
        finally:
            pool.shutdown(wait=True)


@contextlib.contextmanager
def _signals_ignored():
    """No second Ctrl-C (or SIGTERM) while the sandboxes are killed and their files removed."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    before = {s: signal.signal(s, signal.SIG_IGN) for s in (signal.SIGINT, signal.SIGTERM)}
    try:
        yield
    finally:
        for s, handler in before.items():
            signal.signal(s, handler)


# --- The CSV and the feedback ----------------------------------------------------------------


def write_csv(grades: list[Grade], path: Path) -> None:
    """One row per submission: its points per exercise, the total, the exercises failed
    (by name) and any error."""
    path.parent.mkdir(parents=True, exist_ok=True)
    text = io.StringIO()
    writer = csv.writer(text)
    writer.writerow(["submission", *POINTS, "total", "possible", "failed", "error"])
    for g in grades:
        scored = [_number(g.points[name]) for name in POINTS]
        total = [_number(g.total), sum(POINTS.values())]
        writer.writerow([g.submission, *scored, *total, " ".join(g.failed), g.error])
    atomic_write_text(path, text.getvalue())


def write_feedback(grades: list[Grade], folder: Path) -> None:
    """One text file per submission: its points and the verdict of every exercise it lost,
    hint included, to hand back to the student."""
    folder.mkdir(parents=True, exist_ok=True)
    for g in grades:
        lines = [f"{g.submission}: {_number(g.total)} / {sum(POINTS.values())} points"]
        if g.error:
            lines.append(f"not graded: {g.error}")
        lines += [f"note: {note}" for note in g.notes]
        for name in POINTS:
            lines.append(f"\n{name}: {_number(g.points[name])} / {POINTS[name]}")
            if name in g.feedback:
                lines.append(g.feedback[name])
        atomic_write_text(folder / f"{Path(g.submission).stem}.txt", "\n".join(lines) + "\n")


def _number(x: float) -> str:
    return f"{x:g}"
