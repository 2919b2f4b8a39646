"""The release (`python -m revo_lite.teaching.grade release`, `make release`): the student
bundle holds the lessons, the unsolved exercises notebook and the package as a wheel, and no
passage of any answer file (solutions, guide, answers, exam, capstone), in its files or in its
wheel. The release replaces only a folder an earlier release wrote, checks everything before
it writes, and a failure half-way leaves the previous release as it was.

One real release is built (`pip wheel`: about 30 s), into a folder that already holds an
earlier release and a user's folder beside it."""

from __future__ import annotations

import json
import shutil
import zipfile
from pathlib import Path

import jupytext
import pytest
from answer_helpers import ANSWER_FILES, ROOT, passages, student_sources, words, words_of_folder

from revo_lite.teaching import exercises, grade, release


def files_under(folder: Path) -> dict[str, bytes]:
    return {
        str(p.relative_to(folder)): p.read_bytes() for p in sorted(folder.rglob("*")) if p.is_file()
    }


def earlier_release(out: Path) -> None:
    """What an earlier release left (marked), and a user's folder beside it."""
    for part in release.PARTS:
        (out / part).mkdir(parents=True)
        (out / part / release.MARKER).write_text("revo_lite release\n")
        (out / part / "from_an_earlier_release.txt").write_text("old\n")
    (out / "notes").mkdir()
    (out / "notes" / "mine.txt").write_text("a user's notes\n")


@pytest.fixture(scope="module")
def released(tmp_path_factory):
    out = tmp_path_factory.mktemp("dist")
    earlier_release(out)
    assert grade.main(["release", "--out", str(out)]) == 0
    return out


@pytest.fixture(scope="module")
def allowed() -> str:
    return words("\n".join(p.read_text(encoding="utf-8") for p in student_sources()))


def test_the_bundle_holds_the_lessons_the_unsolved_notebook_and_the_wheel_only(released):
    student = released / "student"
    assert sorted(files_under(student)) == [
        release.MARKER,
        "README.md",
        "notebooks/01_vehicle_dynamics.ipynb",
        "notebooks/02_vod.ipynb",
        "notebooks/03_ddpg.ipynb",
        "notebooks/04_prior_knowledge.ipynb",
        "notebooks/exercises/exercises.ipynb",
        "revo_lite-0.1.0-py3-none-any.whl",
    ]
    nb = jupytext.read(student / "notebooks/exercises/exercises.ipynb")
    code = "\n".join(c.source for c in nb.cells if c.cell_type == "code")
    assert code.count("raise NotImplementedError") == len(exercises.EXERCISES)
    for lesson in release.LESSONS:
        assert (student / "notebooks" / lesson).read_bytes() == (
            ROOT / "notebooks" / lesson
        ).read_bytes()


def test_the_wheel_holds_the_package_and_nothing_of_the_notebooks(released):
    with zipfile.ZipFile(released / "student/revo_lite-0.1.0-py3-none-any.whl") as z:
        names = z.namelist()
    tops = {n.split("/")[0] for n in names}
    assert tops == {"revo_lite", "revo_lite_launcher.py", "revo_lite-0.1.0.dist-info"}
    assert "revo_lite/teaching/checking.py" in names
    assert [n for n in names if n.startswith("revo_lite/shipped/") and n.endswith(".pt")]
    assert not [n for n in names if "__pycache__" in n or n.endswith(".pyc")]


@pytest.mark.parametrize("answer_file", ANSWER_FILES, ids=lambda p: p.name)
def test_no_passage_of_an_answer_file_is_in_the_bundle_or_its_wheel(released, allowed, answer_file):
    found_in = passages(answer_file, allowed)
    assert len(found_in) >= 20, "too few passages to tell the file"
    bundle = words_of_folder(released / "student")
    assert [p for p in found_in if f" {p} " in bundle] == []


def test_an_answer_file_put_in_the_bundles_wheel_would_be_found(released, allowed, tmp_path):
    """The search reads inside the wheel: a copy of the bundle whose wheel also holds the
    solutions and the answers gives their passages away."""
    leaky = tmp_path / "student"
    shutil.copytree(released / "student", leaky)
    wheel = leaky / "revo_lite-0.1.0-py3-none-any.whl"
    with zipfile.ZipFile(wheel, "a") as z:
        for path in ANSWER_FILES[:4]:
            z.write(path, f"revo_lite/{path.name}")
    bundle = words_of_folder(leaky)
    for path in ANSWER_FILES[:4]:
        found = passages(path, allowed)
        assert all(f" {p} " in bundle for p in found), path.name


def test_a_release_replaces_its_own_earlier_release_and_nothing_else(released):
    for part in release.PARTS:
        assert (released / part / release.MARKER).is_file()
        assert not (released / part / "from_an_earlier_release.txt").exists()
    assert (released / "notes" / "mine.txt").read_text() == "a user's notes\n"
    assert sorted(p.name for p in released.iterdir()) == ["notes", "student"]


def refused(argv, capsys) -> str:
    assert grade.main(argv) == 2
    captured = capsys.readouterr()
    assert captured.out == "" and captured.err.count("\n") == 1
    return captured.err


def test_a_folder_that_no_release_wrote_is_refused_and_left_as_it_was(tmp_path, capsys):
    out = tmp_path / "dist"
    (out / "student").mkdir(parents=True)
    (out / "student" / "notes.txt").write_text("mine\n")
    err = refused(["release", "--out", str(out)], capsys)
    assert err.startswith(f"grade: error: {out / 'student'} exists and is not a revo_lite release")
    assert files_under(out) == {"student/notes.txt": b"mine\n"}


def test_an_out_that_is_a_file_is_refused(tmp_path, capsys):
    out = tmp_path / "dist"
    out.write_text("a file\n")
    err = refused(["release", "--out", str(out)], capsys)
    assert err == f"grade: error: --out {out} is a file, not a folder\n"
    assert out.read_text() == "a file\n"


def test_a_bad_repository_is_refused_before_anything_is_touched(tmp_path, capsys):
    out = tmp_path / "dist"
    earlier_release(out)
    before = files_under(out)
    err = refused(["release", "--out", str(out), "--repository", str(tmp_path / "no")], capsys)
    assert "is not a revo_lite checkout" in err
    assert files_under(out) == before


def fake_repository(folder: Path, solved: bool = False, pyproject: str | None = None) -> Path:
    """A copy of the repository's release inputs; the exercises solved, or a broken pyproject."""
    folder.mkdir()
    for name in release.PACKAGE_SOURCES:
        source = ROOT / name
        if source.is_dir():
            shutil.copytree(source, folder / name, ignore=shutil.ignore_patterns("__pycache__"))
        else:
            shutil.copyfile(source, folder / name)
    for name in (*release.LESSONS, release.EXERCISES_NOTEBOOK):
        (folder / "notebooks" / name).parent.mkdir(parents=True, exist_ok=True)
        shutil.copyfile(ROOT / "notebooks" / name, folder / "notebooks" / name)
    if solved:
        path = folder / "notebooks" / release.EXERCISES_NOTEBOOK
        nb = json.loads(path.read_text())
        for cell in nb["cells"]:
            source = "".join(cell["source"])
            cell["source"] = source.replace("raise NotImplementedError", "return 0.0")
        path.write_text(json.dumps(nb))
    if pyproject is not None:
        (folder / "pyproject.toml").write_text(pyproject)
    return folder


def test_a_solved_exercises_notebook_is_refused(tmp_path, capsys):
    repository = fake_repository(tmp_path / "repository", solved=True)
    out = tmp_path / "dist"
    err = refused(["release", "--out", str(out), "--repository", str(repository)], capsys)
    assert "has 0 unsolved stubs, not 7" in err
    assert not out.exists()


def test_a_build_that_fails_half_way_leaves_the_earlier_release_as_it_was(tmp_path, capsys):
    repository = fake_repository(tmp_path / "repository", pyproject="[project\nbroken")
    out = tmp_path / "dist"
    earlier_release(out)
    before = files_under(out)
    err = refused(["release", "--out", str(out), "--repository", str(repository)], capsys)
    assert err.startswith("grade: error: pip wheel failed")
    assert files_under(out) == before  # no temporary folder left either


def test_the_student_readme_installs_the_wheel_it_names(released):
    readme = (released / "student" / "README.md").read_text()
    assert 'pip install "./revo_lite-0.1.0-py3-none-any.whl[lab]"' in readme
    with zipfile.ZipFile(released / "student/revo_lite-0.1.0-py3-none-any.whl") as z:
        metadata = z.read("revo_lite-0.1.0.dist-info/METADATA").decode()
    assert "Provides-Extra: lab" in metadata
