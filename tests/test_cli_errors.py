"""The command line on bad input and damaged run directories.

The CLI promises one line on stderr and exit code 2 for any bad input, never a traceback,
and never a half-written or changed file when it refuses. These tests damage the files of
one tiny finished run (trained once per module, a few seconds) in every way we know of -
missing, empty, truncated, garbage, valid format with the wrong content, unwritable - and
drive every command over them.
"""

import json
import math
import shutil
import subprocess
import sys
from dataclasses import dataclass
from pathlib import Path

import pytest
import torch

from revo_lite import experiments
from revo_lite.cli import main
from revo_lite.core.files import write_json

TINY = ["--preset", "smoke", "--updates", "200", "--eval-every", "100", "--eval-paths", "2"]
RUN = "runs/revo+a_seed0"  # the training run inside a `train` run directory
EXAMPLE_SWEEP = Path(__file__).parents[1] / "examples" / "sweep_gamma.json"
UMASK = 0o002  # the umask of conftest.finished_run: files rw-rw-r--


def train_argv(out, *extra):
    return [
        "train",
        "--method",
        "revo+a",
        "--seed",
        "0",
        "--out",
        str(out),
        *TINY,
        "--quiet",
        *extra,
    ]


def cli(argv) -> int:
    """The exit code of `revo-lite ARGV` (argparse's own errors leave via SystemExit)."""
    try:
        return main(argv)
    except SystemExit as exc:
        return exc.code


def make_unfinished(run: Path) -> None:
    """Remove the `done` markers: `train --resume` then loads the latest checkpoint."""
    for done in [run / "done", *run.glob("runs/*/done")]:
        done.unlink()


def writable(folder: Path) -> bool:
    try:
        (folder / ".probe").mkdir()
    except OSError:
        return False
    (folder / ".probe").rmdir()
    return True


@pytest.fixture
def unwritable_dir(tmp_path):
    """A folder in which this user cannot create anything.

    root ignores permission bits (CI runs as root), so for root this is /sys, where the
    kernel refuses new entries to everybody (EPERM)."""
    folder = tmp_path / "read-only"
    folder.mkdir()
    folder.chmod(0o555)
    if writable(folder):
        folder = Path("/sys")
        if writable(folder):
            pytest.skip("no folder on this machine refuses writes to this user")
    yield folder
    (tmp_path / "read-only").chmod(0o755)


def snapshot(root: Path) -> dict:
    """Every file and folder under `root` with its bytes (the lock file aside)."""
    return {
        str(p.relative_to(root)): (p.read_bytes() if p.is_file() else None)
        for p in sorted(root.rglob("*"))
        if p.name != ".lock"
    }


# --- ways to damage a file ----------------------------------------------------------------


def missing(p: Path) -> None:
    p.unlink()


def empty(p: Path) -> None:
    p.write_bytes(b"")


def truncated(p: Path) -> None:
    data = p.read_bytes()
    p.write_bytes(data[: len(data) // 2])


def garbage(p: Path) -> None:
    p.write_bytes(b"\x00\xffnot a revo_lite file\x80\n" * 20)


def wrong_type(p: Path) -> None:
    """The right format, the wrong content."""
    if p.suffix == ".pt":
        torch.save({"actor": 3, "format": "something else"}, p)
    elif p.suffix == ".csv":
        p.write_text("updates,avg_speed\nmany,fast\n")
    else:
        p.write_text('{"unexpected": [1, 2, 3]}\n')


def json_list(p: Path) -> None:
    p.write_text("[1, 2, 3]\n")


def wrong_value(p: Path) -> None:
    """config.json with a field of the wrong type."""
    meta = json.loads(p.read_text())
    meta["config"]["updates"] = "many"
    p.write_text(json.dumps(meta))


def half_row(p: Path) -> None:
    """metrics.csv whose last row was cut after a comma (a half-written last row)."""
    text = p.read_text().rstrip("\n")
    p.write_text(text[: text.rfind(",")])


def damage(run: Path, pattern: str, how) -> None:
    files = sorted(run.glob(pattern))
    assert files, pattern
    for f in files:
        how(f)


@dataclass
class Case:
    command: str  # train (--resume, on an unfinished run), evaluate, report
    target: str  # glob of the files to damage, relative to the run directory
    how: object  # one of the functions above
    expect: str  # what the one line must name

    def __str__(self) -> str:
        return f"{self.command}-{self.target.split('/')[-1]}-{self.how.__name__}"


def argv_for(command: str, run: Path) -> list[str]:
    if command == "train":
        return [*train_argv(run), "--resume"]
    if command == "evaluate":
        return ["evaluate", str(run), "--episodes", "2"]
    return ["report", str(run)]


POLICIES = f"{RUN}/policies/*.pt"
CHECKPOINTS = f"{RUN}/*.pt"  # latest.pt and the one before it
CASES = [
    *(
        Case(cmd, "config.json", how, "config.json")
        for cmd in ("train", "evaluate", "report")
        for how in (missing, empty, truncated, garbage, wrong_type, json_list, wrong_value)
    ),
    *(
        Case(cmd, f"{RUN}/metrics.csv", how, "metrics.csv")
        for cmd in ("train", "evaluate", "report")
        for how in (empty, truncated, garbage, wrong_type, half_row)
    ),
    *(
        Case("evaluate", POLICIES, how, "policy_")
        for how in (empty, truncated, garbage, wrong_type)
    ),
    *(Case("train", CHECKPOINTS, how, ".pt") for how in (empty, truncated, garbage, wrong_type)),
    *(
        Case(cmd, "vod_eval.json", how, "vod_eval.json")
        for cmd in ("train", "report")
        for how in (empty, truncated, garbage, wrong_type, json_list)
    ),
]


@pytest.mark.parametrize("case", CASES, ids=str)
def test_damaged_run_files_give_one_line_and_change_nothing(case, run, capsys):
    if case.command == "train":
        make_unfinished(run)
    damage(run, case.target, case.how)
    before = snapshot(run)
    capsys.readouterr()
    assert main(argv_for(case.command, run)) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert case.expect in err, err
    assert "weights_only" not in err  # torch's advice to unpickle arbitrary code
    assert snapshot(run) == before  # nothing written, nothing half-written


def test_unwritable_outputs_of_evaluate_and_report(run, capsys):
    """Root ignores permission bits, so "unwritable" is a folder where a file must go."""
    (run / "evaluation.json").mkdir()
    before = snapshot(run)
    assert main(["evaluate", str(run), "--episodes", "2"]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "evaluation.json" in err, err
    assert snapshot(run) == before
    shutil.rmtree(run / "figures")
    (run / "figures").write_text("a file where the figures folder goes\n")
    before = snapshot(run)
    assert main(["report", str(run)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "figures" in err, err
    assert snapshot(run) == before


WRITERS = {
    "train": lambda out: train_argv(out),
    "reproduce": lambda out: ["reproduce", "--out", str(out), "--quiet"],
    "sweep": lambda out: ["sweep", str(EXAMPLE_SWEEP), "--out", str(out), "--quiet"],
    "demo": lambda out: ["demo", "--out", str(out), "--updates", "0", "--quiet"],
}


@pytest.mark.parametrize("command", WRITERS)
@pytest.mark.parametrize("where", ["a file", "under a file", "unwritable"])
def test_bad_output_folders_give_one_line(command, where, tmp_path, request, capsys):
    a_file = tmp_path / "a_file"
    a_file.write_text("not a folder\n")
    out = {
        "a file": a_file,
        "under a file": a_file / "run",
        "unwritable": (
            request.getfixturevalue("unwritable_dir") / "run" if where == "unwritable" else None
        ),
    }[where]
    before = snapshot(tmp_path)
    assert main(WRITERS[command](out)) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1, err
    assert str(out) in err, err
    assert snapshot(tmp_path) == before
    assert not out.exists() or out == a_file


@pytest.mark.parametrize("command", ["evaluate", "report"])
@pytest.mark.parametrize("where", ["a file", "missing", "not a run"])
def test_bad_run_arguments_give_one_line(command, where, tmp_path, capsys):
    target = tmp_path / "target"
    if where == "a file":
        target.write_text("not a run\n")
    elif where == "not a run":
        target.mkdir()
        (target / "notes.txt").write_text("my notes\n")
    before = snapshot(tmp_path)
    assert main([command, str(target)]) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and str(target) in err, err
    assert snapshot(tmp_path) == before


def test_a_real_process_prints_one_line_and_no_traceback(run, tmp_path):
    """The same promise end to end, in a separate process (as a student runs it)."""
    damage(run, POLICIES, garbage)  # torch's own error here is long and advises unpickling
    res = subprocess.run(
        [sys.executable, "-m", "revo_lite.cli", "evaluate", str(run), "--episodes", "2"],
        capture_output=True,
        text=True,
    )
    assert res.returncode == 2, res.stderr
    assert len(res.stderr.strip().splitlines()) == 1, res.stderr
    assert "Traceback" not in res.stderr and "policy_" in res.stderr


# --- item 7: a damaged latest checkpoint ---------------------------------------------------


def test_resume_falls_back_to_the_previous_checkpoint(finished_run, run, capsys):
    """latest.pt damaged: resume from the checkpoint before it and redo the lost work."""
    make_unfinished(run)
    truncated(run / RUN / "latest.pt")
    capsys.readouterr()
    assert main([*train_argv(run), "--resume"]) == 0
    err = capsys.readouterr().err
    assert "latest.pt" in err and "previous" in err, err
    # Training is deterministic: the redone checkpoint gives the same metrics row.
    metrics = f"{RUN}/metrics.csv"
    assert (run / metrics).read_text() == (finished_run / metrics).read_text()
    assert experiments.read_metrics(run / metrics)[-1]["updates"] == 200


def test_when_no_checkpoint_loads_the_stated_remedy_works(finished_run, run, capsys):
    make_unfinished(run)
    damage(run, CHECKPOINTS, truncated)
    assert main([*train_argv(run), "--resume"]) == 2
    err = capsys.readouterr().err
    assert "delete latest.pt and previous.pt and run again with --resume" in err, err
    for name in ("latest.pt", "previous.pt"):
        (run / RUN / name).unlink()
    assert main([*train_argv(run), "--resume"]) == 0  # trains again from the start
    metrics = f"{RUN}/metrics.csv"
    assert (run / metrics).read_text() == (finished_run / metrics).read_text()


def test_a_trained_checkpoint_without_its_metrics_is_refused_not_relabelled(
    finished_run, run, capsys
):
    """metrics.csv deleted, latest.pt kept: resuming must not write the trained policy as
    "0 updates" (over policy_000000.pt)."""
    make_unfinished(run)
    policy0 = (run / RUN / "policies" / "policy_000000.pt").read_bytes()
    (run / RUN / "metrics.csv").unlink()
    capsys.readouterr()
    assert main([*train_argv(run), "--resume"]) == 2
    err = capsys.readouterr().err.strip()
    assert "metrics.csv" in err and "checkpoint at" in err and "\n" not in err, err
    assert (run / RUN / "policies" / "policy_000000.pt").read_bytes() == policy0


# --- item 8: temp files of killed processes, two processes on one run ---------------------


def test_temp_files_of_a_killed_run_are_removed_on_the_next_start(run):
    make_unfinished(run)
    stale = [
        run / RUN / ".latest.pt-0badc0de.tmp",  # a checkpoint being written when killed
        run / RUN / ".previous.pt-link.tmp",  # the rotation's hard link
        run / RUN / "policies" / ".policy_000200.pt-0badc0de.tmp",
        run / ".vod_eval.json-0badc0de.tmp",
        run / "figures" / ".fig5_velocity.png-0badc0de.tmp",
    ]
    for f in stale:
        f.write_bytes(b"\0" * 1000)
    keep = run / "notes.tmp"  # not ours: not a name atomic_write makes
    keep.write_text("mine\n")
    assert main([*train_argv(run), "--resume"]) == 0
    assert [f for f in stale if f.exists()] == []
    assert keep.exists()


def test_a_second_process_on_the_same_run_is_refused(run, capsys):
    holder = subprocess.Popen(
        [
            sys.executable,
            "-c",
            "import sys, time\n"
            "from revo_lite.experiments.rundir import run_lock\n"
            "with run_lock(sys.argv[1]):\n"
            "    print('locked', flush=True)\n"
            "    time.sleep(60)\n",
            str(run),
        ],
        stdout=subprocess.PIPE,
        text=True,
    )
    try:
        assert holder.stdout.readline().strip() == "locked"
        before = snapshot(run)
        for argv in ([*train_argv(run), "--resume"], ["report", str(run)]):
            assert main(argv) == 2
            err = capsys.readouterr().err
            assert len(err.strip().splitlines()) == 1 and "in use" in err, err
            assert str(holder.pid) in err, err
        assert snapshot(run) == before
    finally:
        holder.kill()
        holder.wait()
    assert main(["report", str(run)]) == 0  # the lock went with the process


# --- item 9: everything validated before the run directory is created ----------------------


@pytest.mark.parametrize("seed", ["-1", "100000000000000000000000", "two"])
def test_bad_seeds_fail_before_anything_is_written(seed, tmp_path, capsys):
    out = tmp_path / "run"
    argv = train_argv(out)
    argv[argv.index("--seed") + 1] = seed
    assert cli(argv) == 2
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "--seed" in err, err
    assert not out.exists()
    assert cli(["demo", "--out", str(out), "--seed", seed, "--updates", "0"]) == 2
    assert not out.exists()


def test_updates_alone_gets_a_checkpoint_interval_that_divides_it(tmp_path, capsys):
    """--updates 1200 with the smoke preset (checkpoint every 1000) is not an error."""
    from revo_lite.cli import build_parser, experiment_config

    args = build_parser().parse_args(train_argv(tmp_path / "r"))
    args.updates, args.eval_every = 1200, None
    cfg = experiment_config(args)
    assert (cfg.updates, cfg.eval_every) == (1200, 600)
    # Both given and incompatible: the message names both options, nothing is written.
    out = tmp_path / "run"
    argv = train_argv(out)
    argv[argv.index("--updates") + 1] = "1200"
    argv[argv.index("--eval-every") + 1] = "500"
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert "--updates 1200" in err and "--eval-every 500" in err, err
    assert not out.exists()


# --- item 10: strict JSON, the umask, unfinished runs --------------------------------------


def test_json_files_are_strict_json(run):
    def refuse(name):
        raise AssertionError(f"{name} in a JSON file")

    # One episode: no Welch t-test possible, its statistic and p-value are undefined.
    assert main(["evaluate", str(run), "--episodes", "1"]) == 0
    result = json.loads((run / "evaluation.json").read_text(), parse_constant=refuse)
    assert result["revo+a"]["p_value"] is None
    write_json(run / "x.json", {"a": [math.nan, math.inf, 1.5]})
    assert json.loads((run / "x.json").read_text(), parse_constant=refuse) == {
        "a": [None, None, 1.5]
    }


def test_every_file_honours_the_umask(finished_run):
    """Written under umask 002: rw-rw-r-- for every file (mkstemp alone gives rw-------)."""
    modes = {
        str(p.relative_to(finished_run)): oct(p.stat().st_mode & 0o777)
        for p in finished_run.rglob("*")
        if p.is_file()
    }
    assert len(modes) > 8
    assert {k: m for k, m in modes.items() if m != oct(0o666 & ~UMASK)} == {}


def test_report_on_an_unfinished_run_says_so(run, capsys):
    make_unfinished(run)
    assert main(["report", str(run)]) == 0
    out = capsys.readouterr().out
    assert "unfinished" in out, out
    assert "unfinished" in (run / "summary.md").read_text()


def test_report_on_a_finished_run_does_not_say_unfinished(run, capsys):
    assert main(["report", str(run)]) == 0
    assert "unfinished" not in capsys.readouterr().out
    assert "unfinished" not in (run / "summary.md").read_text()
