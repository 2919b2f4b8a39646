"""A run directory is a sandbox, and every input is checked before anything is written.

The bad-input table of the reliability issue: each test is one way a careful student or a
hostile classmate broke a command, and the claim that it now gives one line and exit code
2 (or does the right thing) and leaves every file as it was.
"""

import os
from pathlib import Path

import pytest

from revo_lite.cli import main
from revo_lite.core.files import atomic_write_text, is_stale_temp_file
from revo_lite.experiments.rundir import remove_stale_temp_files

TINY = ["--preset", "smoke", "--updates", "200", "--eval-every", "100", "--eval-paths", "2"]


def cli(argv) -> int:
    try:
        return main([str(a) for a in argv])
    except SystemExit as exc:
        return exc.code


def snapshot(root: Path) -> dict:
    """Every file and link below `root` with its bytes (or link target) and mtime, but the
    lock files (a command that takes the lock writes its pid there, as the README says)."""
    found = {}
    for folder, subdirs, files in os.walk(root):
        for name in subdirs + files:
            p = Path(folder, name)
            if name == ".lock" and not p.is_symlink():
                continue
            if p.is_symlink():
                found[str(p)] = ("link", os.readlink(p))
            elif p.is_file():
                found[str(p)] = (p.read_bytes(), p.stat().st_mtime_ns)
    return found


@pytest.fixture(scope="module")
def finished_run(tmp_path_factory):
    out = tmp_path_factory.mktemp("finished") / "run"
    argv = ["train", "--method", "revo+a", "--out", out, *TINY, "--quiet"]
    assert cli(argv) == 0
    return out


@pytest.fixture
def run(finished_run, tmp_path):
    import shutil

    copy = tmp_path / "run"
    shutil.copytree(finished_run, copy)
    return copy


# --- 1. the temp-file cleanup and the demo's folder ---------------------------------------


def test_demo_refuses_a_foreign_folder_and_deletes_nothing_in_it(tmp_path, capsys):
    thesis = tmp_path / "home" / "thesis"
    thesis.mkdir(parents=True)
    (thesis / ".chapter1.tmp").write_text("notes")
    (thesis / "draft.tmp.png").write_text("figure")
    before = snapshot(tmp_path / "home")
    assert cli(["demo", "--out", tmp_path / "home", "--updates", "0", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "not a revo_lite demo folder" in err
    assert snapshot(tmp_path / "home") == before


def test_stale_temp_names_are_only_the_ones_the_package_writes():
    assert is_stale_temp_file(".metrics.csv-0a1b2c3d.tmp")
    assert is_stale_temp_file(".previous.pt-link.tmp")
    for foreign in (".chapter1.tmp", "notes.tmp", "fig.tmp.png", ".x-0A1B2C3D.tmp", ".x-123.tmp"):
        assert not is_stale_temp_file(foreign), foreign


def test_the_cleanup_removes_package_temp_files_only_in_the_package_folders(tmp_path):
    ours = [
        tmp_path / ".config.json-0123abcd.tmp",
        tmp_path / "figures" / ".fig5.png-89abcdef.tmp",
        tmp_path / "runs" / "revo+a_seed0" / ".latest.pt-00000000.tmp",
        tmp_path / "runs" / "revo+a_seed0" / ".previous.pt-link.tmp",
        tmp_path / "runs" / "revo+a_seed0" / "policies" / ".policy_5.pt-ffffffff.tmp",
    ]
    foreign = [
        tmp_path / ".notes.tmp",
        tmp_path / "thesis" / ".chapter-0123abcd.tmp",  # right name, a folder not ours
        tmp_path / "runs" / "revo+a_seed0" / "data" / ".x-0123abcd.tmp",
    ]
    for p in ours + foreign:
        p.parent.mkdir(parents=True, exist_ok=True)
        p.write_text("x")
    assert sorted(remove_stale_temp_files(tmp_path)) == sorted(ours)
    assert all(p.exists() for p in foreign) and not any(p.exists() for p in ours)


def test_demo_with_other_options_on_a_demo_folder_refuses_before_writing(tmp_path, capsys):
    out = tmp_path / "demo"
    assert cli(["demo", "--out", out, "--updates", "0", "--quiet"]) == 0
    before = snapshot(out)
    assert cli(["demo", "--out", out, "--updates", "0", "--seed", "1", "--quiet"]) == 2
    assert "different configuration" in capsys.readouterr().err
    assert snapshot(out) == before


def test_a_demo_folder_of_a_version_without_the_marker_is_still_taken(tmp_path):
    out = tmp_path / "demo"
    out.mkdir()
    (out / "vod_profile.png").write_bytes(b"old figure")
    assert cli(["demo", "--out", out, "--updates", "0", "--quiet"]) == 0
    assert (out / "demo.json").exists() and (out / "vod_profile.png").read_bytes() != b"old"


# --- 2, 3. symbolic links inside a run directory -----------------------------------------


def test_a_lock_that_is_a_symlink_is_refused_and_its_target_untouched(run, tmp_path, capsys):
    victim = tmp_path / "victim.txt"
    victim.write_text("my notes\n")
    (run / ".lock").unlink(missing_ok=True)
    (run / ".lock").symlink_to(victim)
    assert cli(["report", run]) == 2
    assert "symbolic link" in capsys.readouterr().err
    assert victim.read_text() == "my notes\n"


@pytest.mark.parametrize("linked", ["figures", "runs/revo+a_seed0", "runs"])
def test_a_linked_folder_inside_a_run_directory_is_refused(run, tmp_path, linked, capsys):
    elsewhere = tmp_path / "elsewhere"
    (run / linked).rename(elsewhere)
    (run / linked).symlink_to(elsewhere, target_is_directory=True)
    before = snapshot(tmp_path)
    assert cli(["report", run]) == 2
    assert cli(["train", "--method", "revo+a", "--out", run, *TINY, "--quiet", "--resume"]) == 2
    err = capsys.readouterr().err
    assert err.count("symbolic link") == 2
    assert snapshot(tmp_path) == before


def test_a_linked_file_inside_a_run_directory_is_refused(run, tmp_path, capsys):
    target = tmp_path / "summary_elsewhere.md"
    target.write_text("mine\n")
    (run / "summary.md").unlink()
    (run / "summary.md").symlink_to(target)
    assert cli(["report", run]) == 2
    assert target.read_text() == "mine\n"


def test_atomic_write_replaces_a_link_never_its_target(tmp_path):
    target = tmp_path / "target.txt"
    target.write_text("kept\n")
    (tmp_path / "link.txt").symlink_to(target)
    atomic_write_text(tmp_path / "link.txt", "new\n")
    assert target.read_text() == "kept\n" and not (tmp_path / "link.txt").is_symlink()
