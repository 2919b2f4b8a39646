"""The course release: what the students get and what the teacher grades with
(`python -m revo_lite.teaching.grade release`, `make release`).

`write_release(repository, out)` writes ``out/student/``, the student bundle: the four
lessons and the exercises notebook, unsolved (``notebooks/0N_*.ipynb``,
``notebooks/exercises/exercises.ipynb``, as in the repository, so that their links to each
other work), the package as a wheel (``pip wheel --no-deps`` of the repository's package) and
a README saying how to install it. Nothing else: no ``solutions.py``, no teacher's guide
(``notebooks/TEACHERS.md``, ``notebooks/teachers/``: the answers, the exam bank, the
capstone), no exercises README for teachers. The wheel holds the package (``revo_lite/``, its
shipped policies and results) and nothing of ``notebooks/``; `write_release` refuses a wheel
that holds a file named like an answer file.

Grading needs nothing from the release: its checks are the installed revo_lite's
(`revo_lite.teaching.grading`).

It touches nothing before everything is checked: the repository holds the package, the
lessons and the notebook with every stub unsolved; the folder is either absent or a release
this function wrote (it holds `MARKER`). A folder without the marker (a user's notes, say) is
never deleted: the release is refused. The bundle is built in a temporary folder inside
``out`` and then renamed into place; a failure half-way leaves the previous release as it was.
"""

from __future__ import annotations

import json
import shutil
import subprocess
import sys
import tempfile
import zipfile
from pathlib import Path

from revo_lite.teaching.exercises import EXERCISES

REPOSITORY = Path(__file__).resolve().parents[2]  # the checkout revo_lite is imported from
MARKER = ".revo_lite_release"  # in each folder a release wrote: only those are replaced
PARTS = ("student",)
LESSONS = (
    "01_vehicle_dynamics.ipynb",
    "02_vod.ipynb",
    "03_ddpg.ipynb",
    "04_prior_knowledge.ipynb",
)
EXERCISES_NOTEBOOK = "exercises/exercises.ipynb"  # under notebooks/
# What the wheel is built from (a copy, so that no stale build/ or *.egg-info of the
# repository, and no cache, ends up in it): pyproject.toml names the other three.
PACKAGE_SOURCES = ("pyproject.toml", "README.md", "revo_lite_launcher.py", "revo_lite")
# Names of the answer files: none may be in the wheel.
ANSWER_FILE_NAMES = {
    "solutions.py",
    "answers.md",
    "exam.md",
    "capstone.md",
    "TEACHERS.md",
    "check_answers.py",
    "grade_capstone.py",
}
STUDENT_README = """\
# revo_lite: the student's copy

- `notebooks/01_vehicle_dynamics.ipynb` ... `notebooks/04_prior_knowledge.ipynb`: the four
  lessons; run each from the top.
- `notebooks/exercises/exercises.ipynb`: seven functions to write; the cell after each one
  checks it and prints [PASS] or [FAIL] with a hint.
- `{wheel}`: the package the notebooks import.

Install (Python >= 3.10), in a virtual environment, from this folder:

    python -m venv .venv
    . .venv/bin/activate        # Windows: .venv\\Scripts\\activate
    pip install "./{wheel}[lab]" --extra-index-url https://download.pytorch.org/whl/cpu
    jupyter lab notebooks/

(`[lab]` adds JupyterLab; the extra index gives torch's CPU build, without it pip may pull a
multi-GB CUDA build.) The results the lessons refer to (docs/results.md) are on the course
site. Hand in `notebooks/exercises/exercises.ipynb` as your teacher asks.
"""


def write_release(repository: Path, out: Path) -> Path:
    """Write `out/student/` (the bundle); return it. Raises ValueError (bad input, nothing
    written) or RuntimeError (a tool failed; the previous release, if any, is left as it
    was)."""
    repository, out = Path(repository), Path(out)
    _check_repository(repository)
    _check_out(out)
    out.mkdir(parents=True, exist_ok=True)
    work = Path(tempfile.mkdtemp(prefix=".revo_lite_release_", dir=out))
    try:
        _write_student(repository, work / "student")
        for part in PARTS:  # the previous release aside, the new one in, then the old gone
            if (out / part).exists():
                (out / part).rename(work / f"previous_{part}")
            (work / part).rename(out / part)
    finally:
        shutil.rmtree(work, ignore_errors=True)
    return out / "student"


# --- Checks, before anything is written ----------------------------------------------------


def _check_repository(repository: Path) -> None:
    missing = [name for name in PACKAGE_SOURCES if not (repository / name).exists()]
    notebooks = [repository / "notebooks" / name for name in (*LESSONS, EXERCISES_NOTEBOOK)]
    missing += [str(p.relative_to(repository)) for p in notebooks if not p.is_file()]
    if missing:
        raise ValueError(
            f"--repository {repository} is not a revo_lite checkout (no {', '.join(missing)}): "
            "give the folder that holds pyproject.toml, revo_lite/ and notebooks/"
        )
    exercises = repository / "notebooks" / EXERCISES_NOTEBOOK
    try:
        cells = json.loads(exercises.read_text(encoding="utf-8"))["cells"]
        code = "".join(
            "".join(c["source"]) if isinstance(c["source"], list) else c["source"]
            for c in cells
            if c["cell_type"] == "code"
        )
    except (ValueError, KeyError, TypeError):
        raise ValueError(f"{exercises} is not a notebook") from None
    stubs = code.count("raise NotImplementedError")
    if stubs != len(EXERCISES):
        raise ValueError(
            f"{exercises} has {stubs} unsolved stubs, not {len(EXERCISES)}: the student's copy "
            "must be the unsolved notebook (git checkout it, or strip the solved cells)"
        )


def _check_out(out: Path) -> None:
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")
    for part in PARTS:
        folder = out / part
        if folder.is_symlink() or (folder.exists() and not (folder / MARKER).is_file()):
            raise ValueError(
                f"{folder} exists and is not a revo_lite release (no {MARKER} in it): "
                "move it away or give another --out; nothing was written"
            )


# --- The student bundle --------------------------------------------------------------------


def _write_student(repository: Path, student: Path) -> None:
    for name in (*LESSONS, EXERCISES_NOTEBOOK):
        target = student / "notebooks" / name
        target.parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(repository / "notebooks" / name, target)
    wheel = _build_wheel(repository, student)
    (student / "README.md").write_text(STUDENT_README.format(wheel=wheel.name))
    (student / MARKER).write_text("revo_lite release: the student bundle\n")


def _build_wheel(repository: Path, folder: Path) -> Path:
    """`pip wheel --no-deps` of a clean copy of the package's sources into `folder`."""
    with tempfile.TemporaryDirectory(prefix="revo_lite_wheel_") as tmp:
        source = Path(tmp) / "source"
        source.mkdir()
        for name in PACKAGE_SOURCES:
            if (repository / name).is_dir():
                ignore = shutil.ignore_patterns("__pycache__", "*.pyc", "*.egg-info")
                shutil.copytree(repository / name, source / name, ignore=ignore)
            else:
                shutil.copyfile(repository / name, source / name)
        command = [sys.executable, "-m", "pip", "wheel", "--no-deps", "--quiet"]
        run = subprocess.run(
            [*command, "--wheel-dir", str(folder), str(source)],
            capture_output=True,
            text=True,
            check=False,
        )
    wheels = sorted(folder.glob("revo_lite-*.whl"))
    if run.returncode != 0 or len(wheels) != 1:
        lines = (run.stderr or run.stdout or "").strip().splitlines()
        raise RuntimeError(f"pip wheel failed: {lines[-1] if lines else run.returncode}")
    with zipfile.ZipFile(wheels[0]) as z:
        answers = [n for n in z.namelist() if Path(n).name in ANSWER_FILE_NAMES]
    if answers:
        raise RuntimeError(f"the wheel holds answer files: {', '.join(answers)}")
    return wheels[0]
