"""A run directory is a sandbox, and every input is checked before anything is written.

The bad-input table of the reliability issue: each test is one way a careful student or a
hostile classmate broke a command, and the claim that it now gives one line and exit code
2 (or does the right thing) and leaves every file as it was.
"""

import json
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
    lock files (a command that takes the lock writes its pid there, as book/cli.md says)."""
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


# --- 4, 5. sweep files: one schema, checked before anything is written ---------------------

LONG = "a" * 300
BAD_SWEEPS = {
    "seeds not a list": {"seeds": 0},
    "a fractional count": {"base": {"eval_paths": 2.5}},
    "a negative seed": {"base": {"eval_seed": -1}},
    "a seed that is text": {"base": {"eval_seed": "a"}},
    "a bool as a seed": {"seeds": [True]},
    "a 300-character name": {"settings": [{"name": LONG}]},
    "a setting named ..": {"settings": [{"name": ".."}]},
    "a setting named .": {"settings": [{"name": "."}]},
    "a setting name with a slash": {"settings": [{"name": "a/b"}]},
    "no methods": {"methods": []},
    "a bool as a count": {"base": {"updates": True}},
    "text for a list of factors": {"base": {"vod_factors": "abc"}},
    "a seed twice": {"seeds": [0, 0]},
    "a method twice": {"methods": ["revo+a", "revo+a"]},
    "a huge grid": {"grid": {"ddpg.gamma": list(range(20)), "ddpg.tau": list(range(20))}},
    "a preset that is a number": {"preset": 3},
    "prioritised replay with twin critics": {
        "base": {"ddpg.replay_alpha": 0.6, "ddpg.twin_critics": True}
    },
    "prioritised replay with a cost budget": {
        "settings": [{"name": "per_lag", "ddpg.replay_alpha": 0.6, "ddpg.cost_budget": 0.01}]
    },
    "replay_alpha above 1": {"grid": {"ddpg.replay_alpha": [0.6, 50.0]}},
    "n_step of a billion": {"base": {"ddpg.n_step": 10**9}},
}


@pytest.mark.parametrize("spec", BAD_SWEEPS.values(), ids=BAD_SWEEPS)
def test_a_bad_sweep_file_is_refused_in_one_line_before_anything_is_written(tmp_path, spec, capsys):
    file = tmp_path / "sweep.json"
    file.write_text(json.dumps({"preset": "smoke", **spec}))
    assert cli(["sweep", file, "--out", tmp_path / "out", "--quiet"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and str(file) in err
    assert not (tmp_path / "out").exists()


# --- 6, 9. config.json and vod_eval.json edited by hand ------------------------------------


@pytest.mark.parametrize(
    "key, value",
    [("final_episodes", 1.5), ("final_seed", -5), ("eval_paths", float("nan")),
     ("eval_every", True), ("seeds", [0, 0])],
)  # fmt: skip
def test_an_edited_config_json_names_the_file_and_the_field(run, key, value, capsys):
    path = run / "config.json"
    meta = json.loads(path.read_text())
    meta["config"][key] = value
    path.write_text(json.dumps(meta))  # json writes NaN as NaN, which Python reads back
    before = snapshot(run)
    assert cli(["evaluate", run]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "config.json" in err and key in err
    assert snapshot(run) == before


@pytest.mark.parametrize("value", ["fast", 0, -3.0, True])
def test_a_vod_eval_json_with_a_wrong_speed_is_damaged_not_a_traceback(run, value, capsys):
    path = run / "vod_eval.json"
    data = json.loads(path.read_text())
    data["avg_speed"] = value
    path.write_text(json.dumps(data))
    before = snapshot(run)
    assert cli(["report", run]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "vod_eval.json is damaged" in err and "avg_speed" in err
    assert snapshot(run) == before


# --- 7. metrics.csv out of range --------------------------------------------------------------


@pytest.mark.parametrize("rate", ["nan", "5.0", "-0.5"])
def test_a_metrics_csv_failure_rate_out_of_range_is_damaged(run, rate, capsys):
    import csv
    import io

    path = run / "runs" / "revo+a_seed0" / "metrics.csv"
    rows = list(csv.DictReader(io.StringIO(path.read_text())))
    rows[-1]["failure_rate"] = rate
    buf = io.StringIO()
    writer = csv.DictWriter(buf, fieldnames=list(rows[0]), lineterminator="\n")
    writer.writeheader()
    writer.writerows(rows)
    path.write_text(buf.getvalue())
    before = snapshot(run)
    for command in (["report", run], ["evaluate", run]):
        assert cli(command) == 2
        err = capsys.readouterr().err
        assert "metrics.csv is damaged" in err and "failure_rate" in err
    assert snapshot(run) == before


# --- 11. REVO+A's wrapper checks actions like the other methods ---------------------------


@pytest.mark.parametrize("action", [[float("inf")], ["0.5"], [True], [0.5j], [0.1, 0.2]])
def test_revo_a_refuses_the_actions_every_other_method_refuses(action):
    import numpy as np

    from revo_lite import make_env

    for method in ("vod", "revo", "revo+a", "revo+f"):
        env = make_env(method)
        env.reset(seed=0)
        with pytest.raises(ValueError, match="action"):
            env.step(np.array(action))


def test_revo_a_step_before_reset_is_gymnasiums_reset_needed():
    import gymnasium as gym
    import numpy as np

    from revo_lite import make_env

    for method in ("vod", "revo+a"):
        with pytest.raises(gym.error.ResetNeeded):
            make_env(method).step(np.zeros(1))


# --- 14, 15. Ctrl-C and SIGTERM to any process of a reproduce ------------------------------


def _children(pid: int) -> list[int]:
    try:
        return [int(x) for x in Path(f"/proc/{pid}/task/{pid}/children").read_text().split()]
    except FileNotFoundError:
        return []


def _two_training_workers(pid: int) -> list[int]:
    """The two worker processes of driver `pid`, once they have trained for 2 s."""
    import time

    start = time.monotonic()
    while len(_children(pid)) < 2 and time.monotonic() - start < 180:
        time.sleep(0.2)
    time.sleep(2)  # the workers are training
    workers = _children(pid)
    assert len(workers) == 2, "the workers did not start"
    return workers


def _alive(pid: int) -> bool:
    try:  # a zombie (exited, not yet reaped) is not running
        return Path(f"/proc/{pid}/stat").read_text().split()[2] != "Z"
    except FileNotFoundError:
        return False


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux's /proc")
@pytest.mark.parametrize("signame, target", [("SIGINT", "driver"), ("SIGTERM", "worker")])
def test_a_signal_to_the_driver_or_a_worker_stops_them_all_in_seconds(tmp_path, signame, target):
    import signal
    import subprocess
    import sys
    import time

    argv = ["reproduce", "--preset", "smoke", "--out", tmp_path / "rp", "--jobs", "2", "--quiet"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "revo_lite.cli", *map(str, argv)], stderr=subprocess.PIPE, text=True
    )
    try:
        workers = _two_training_workers(proc.pid)
        os.kill(proc.pid if target == "driver" else workers[0], getattr(signal, signame))
        sent = time.monotonic()
        rc = proc.wait(timeout=60)
        stopped_s = time.monotonic() - sent
    finally:
        proc.kill()
    assert rc == 130 and stopped_s < 15
    assert not any(_alive(w) for w in workers)
    err = proc.stderr.read()
    assert err.count("\n") == 1 and "interrupted" in err


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux's /proc")
def test_sigterm_to_a_script_that_calls_reproduce_stops_its_workers_too(tmp_path):
    """Not only the CLI: a plain script driving `reproduce` (no signal handler of its own)
    and sent SIGTERM leaves no worker training behind."""
    import signal
    import subprocess
    import sys
    import time

    script = (
        "import sys\n"
        "from revo_lite.experiments import ExperimentConfig\n"
        "from revo_lite.experiments.runner import reproduce\n"
        "reproduce(sys.argv[1], ExperimentConfig.smoke(), jobs=2, progress=False)\n"
    )
    proc = subprocess.Popen([sys.executable, "-c", script, str(tmp_path / "rp")])
    workers = []
    try:
        workers = _two_training_workers(proc.pid)
        os.kill(proc.pid, signal.SIGTERM)
        proc.wait(timeout=60)
        deadline = time.monotonic() + 15
        while any(_alive(w) for w in workers) and time.monotonic() < deadline:
            time.sleep(0.2)
    finally:
        proc.kill()
        left = [w for w in workers if _alive(w)]
        for w in left:  # orphans of the failed case: not left training after the test
            os.kill(w, signal.SIGKILL)
    assert not left, "the workers went on training after the driver got SIGTERM"


@pytest.mark.skipif(not Path("/proc/self/task").exists(), reason="needs Linux's /proc")
def test_a_killed_worker_fails_its_own_run_only_and_is_reported_in_seconds(tmp_path):
    """kill -9 of one worker (the OOM killer's way): within seconds rc 1 and one line that
    names the run of the dead worker as failed, and only it; the runs stopped with it are
    counted as stopped, not failed, and no worker is left running."""
    import re
    import signal
    import subprocess
    import sys
    import time

    out = tmp_path / "rp"
    argv = ["reproduce", "--preset", "smoke", "--out", out, "--jobs", "2", "--quiet"]
    proc = subprocess.Popen(
        [sys.executable, "-m", "revo_lite.cli", *map(str, argv)], stderr=subprocess.PIPE, text=True
    )
    try:
        workers = _two_training_workers(proc.pid)
        os.kill(workers[0], signal.SIGKILL)
        sent = time.monotonic()
        rc = proc.wait(timeout=120)
        stopped_s = time.monotonic() - sent
    finally:
        proc.kill()
    err = proc.stderr.read()
    assert rc == 1 and stopped_s < 15, (rc, stopped_s, err)
    assert not any(_alive(w) for w in workers)
    assert err.count("\n") == 1 and "--resume" in err, err
    # One job per method, its seeds trained together (and Fig. 8's two single-path learners
    # queued behind them): the dead worker's job names its seeds.
    failed = re.search(r"1 of 5 jobs failed \((revo\S*) seeds? ([\d, ]+): ([^)]*)\)", err)
    assert failed, err
    method, seeds, reason = failed.groups()
    assert "SIGKILL" in reason
    for seed in seeds.split(", "):
        run = out / "runs" / f"{method}_seed{seed}"
        assert not (run / "done").exists()  # it had not finished: it did fail


def test_ctrl_c_while_the_command_imports_torch_is_one_line(monkeypatch, capsys):
    import revo_lite.cli as cli_module

    def interrupted_import():
        raise KeyboardInterrupt  # what Ctrl-C does inside `import torch`

    monkeypatch.setattr(cli_module, "build_parser", interrupted_import)
    assert cli_module.main(["report", "x"]) == 130
    assert capsys.readouterr().err.count("\n") == 1


# --- 10. a Ray address nobody answers at ------------------------------------------------------


@pytest.mark.parametrize("address", ["127.0.0.1:1", "ray://127.0.0.1:1", "auto", "nonsense"])
def test_an_unreachable_ray_address_fails_fast_in_one_line_and_writes_nothing(
    tmp_path, address, capsys
):
    import time

    pytest.importorskip("ray")
    start = time.monotonic()
    argv = ["reproduce", "--preset", "smoke", "--backend", "ray", "--address", address]
    assert cli([*argv, "--out", tmp_path / "out", "--quiet"]) == 2
    assert time.monotonic() - start < 30
    assert capsys.readouterr().err.count("\n") == 1
    assert not (tmp_path / "out").exists()


# --- 17. the smaller ones -----------------------------------------------------------------------


def test_a_control_step_of_a_billion_seconds_is_refused_at_construction():
    from revo_lite import EnvConfig

    with pytest.raises(ValueError, match="simulator steps per control step"):
        EnvConfig(control_dt_s=1e9)


def test_evaluate_without_paths_names_the_argument():
    from revo_lite import evaluate

    with pytest.raises(ValueError, match="paths must be a non-empty list"):
        evaluate(None, "vod", [])


def test_a_latest_pt_that_is_a_folder_is_named_as_a_folder(run, capsys):
    latest = run / "runs" / "revo+a_seed0" / "latest.pt"
    previous = latest.with_name("previous.pt")
    latest.unlink()
    latest.mkdir()
    previous.unlink(missing_ok=True)
    for done in [run / "done", *run.glob("runs/*/done")]:
        done.unlink()
    argv = ["train", "--method", "revo+a", "--out", run, *TINY, "--quiet", "--resume"]
    assert cli(argv) == 2
    assert "latest.pt is a folder" in capsys.readouterr().err


# --- the schema under random input: a value, or a one-line ValueError, never a traceback ----

from hypothesis import HealthCheck, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

SETTING_KEYS = ["updates", "eval_every", "eval_paths", "eval_seed", "seeds", "methods",
                "ddpg.gamma", "ddpg.batch_size", "ddpg.hidden_sizes", "env.observe_roll",
                "env.vod.lateral_margin", "vod_factors", "n_envs", "name", "..", "x.y"]  # fmt: skip
SCALARS = (
    st.none() | st.booleans() | st.integers(-(2**70), 2**70)
    | st.floats(allow_nan=True, allow_infinity=True) | st.text(max_size=8)
)  # fmt: skip
JSON_VALUES = st.recursive(
    SCALARS,
    lambda inner: (
        st.lists(inner, max_size=3)
        | st.dictionaries(st.sampled_from(SETTING_KEYS), inner, max_size=3)
    ),
    max_leaves=6,
)
SWEEP_FILES = st.dictionaries(
    st.sampled_from(["preset", "methods", "seeds", "base", "grid", "settings", "other"]),
    JSON_VALUES | st.just("smoke") | st.just(["revo+a"]) | st.just([0, 1]),
    max_size=6,
)
ANY_FIXTURE = [HealthCheck.function_scoped_fixture, HealthCheck.too_slow]


@settings(max_examples=150, deadline=None, suppress_health_check=ANY_FIXTURE)
@given(data=SWEEP_FILES)
def test_any_sweep_file_gives_rc_0_or_one_line_and_rc_2_and_writes_nothing(
    data, tmp_path, monkeypatch, capsys
):
    from revo_lite import experiments

    reached = []
    monkeypatch.setattr(experiments, "sweep", lambda out, *a, **k: reached.append(out) or out)
    file, out = tmp_path / "sweep.json", tmp_path / "out"
    file.write_text(json.dumps(data))
    capsys.readouterr()
    rc = cli(["sweep", file, "--out", out, "--quiet"])
    err = capsys.readouterr().err
    assert rc in (0, 2), err
    if rc == 2:
        assert err.count("\n") == 1 and not reached
    assert not out.exists()  # the training (faked here) is the first thing that writes


def _edit(config: dict, path: list[str], value) -> dict:
    config = json.loads(json.dumps(config))
    node = config
    for key in path[:-1]:
        node = node[key]
    node[path[-1]] = value
    return config


def _leaf_paths(node, prefix=()) -> list[list[str]]:
    if isinstance(node, dict):
        return [p for k, v in node.items() for p in _leaf_paths(v, (*prefix, k))]
    return [list(prefix)]


@settings(max_examples=40, deadline=None, suppress_health_check=ANY_FIXTURE)
@given(data=st.data())
def test_any_edit_of_config_json_gives_rc_0_or_one_line_and_rc_2(
    finished_run, tmp_path, data, capsys
):
    import shutil

    meta = json.loads((finished_run / "config.json").read_text())
    path = data.draw(st.sampled_from(_leaf_paths(meta["config"])))
    value = data.draw(SCALARS | st.lists(SCALARS, max_size=3))
    run = tmp_path / "edited"
    shutil.rmtree(run, ignore_errors=True)
    shutil.copytree(finished_run, run)
    meta["config"] = _edit(meta["config"], path, value)
    (run / "config.json").write_text(json.dumps(meta))
    before = snapshot(run)
    capsys.readouterr()
    rc = cli(["report", run])
    err = capsys.readouterr().err
    assert rc in (0, 2), err
    if rc == 2:
        assert err.count("\n") == 1 and snapshot(run) == before


# --- 13. a crafted checkpoint that passes weights_only ---------------------------------------


@pytest.mark.parametrize("field, value", [("buffer_size", 10**13), ("obs_dim", 10**7)])
def test_a_crafted_checkpoint_is_refused_before_it_allocates(run, field, value, capsys):
    import torch

    from revo_lite.core.files import RunFileError
    from revo_lite.ddpg import load_agent

    folder = run / "runs" / "revo+a_seed0"
    for name in ("latest.pt", "previous.pt"):
        ckpt = torch.load(folder / name, weights_only=True)
        if field == "obs_dim":
            ckpt["obs_dim"] = value
        else:
            ckpt["config"][field] = value
        torch.save(ckpt, folder / name)
    with pytest.raises(RunFileError, match="latest.pt is damaged"):
        load_agent(folder / "latest.pt")  # sized before allocating, even without a run
    for done in [run / "done", *run.glob("runs/*/done")]:
        done.unlink()
    argv = ["train", "--method", "revo+a", "--out", run, *TINY, "--quiet", "--resume"]
    assert cli(argv) == 2
    assert "no checkpoint" in capsys.readouterr().err


def test_a_checkpoint_of_other_settings_than_config_json_is_refused(run, capsys):
    import torch

    folder = run / "runs" / "revo+a_seed0"
    ckpt = torch.load(folder / "latest.pt", weights_only=True)
    ckpt["config"]["gamma"] = 0.5  # a valid config, but not this run's
    torch.save(ckpt, folder / "latest.pt")
    for done in [run / "done", *run.glob("runs/*/done")]:
        done.unlink()
    argv = ["train", "--method", "revo+a", "--out", run, *TINY, "--quiet", "--resume"]
    assert cli(argv) == 0  # resumed from previous.pt, with a warning naming latest.pt
    err = capsys.readouterr().err
    assert "latest.pt is damaged (not what revo_lite saved there)" in err


def test_ctrl_c_while_the_package_itself_imports_is_one_line(monkeypatch, capsys):
    import builtins
    import sys

    import revo_lite_launcher

    real_import = builtins.__import__

    def interrupted(name, *args, **kwargs):
        if name == "revo_lite.cli":  # Ctrl-C inside `import gymnasium` of revo_lite/__init__
            raise KeyboardInterrupt
        return real_import(name, *args, **kwargs)

    monkeypatch.delitem(sys.modules, "revo_lite.cli")
    monkeypatch.setattr(builtins, "__import__", interrupted)
    assert revo_lite_launcher.main() == 130
    assert capsys.readouterr().err == "revo-lite: interrupted\n"


@pytest.mark.parametrize(
    "module, argv, entry, message",
    [
        (  # the launcher: numpy and gymnasium import in the command's first second
            "revo_lite.cli",
            ["revo-lite", "reproduce", "--preset", "smoke", "--out", "{out}"],
            "main",
            "revo-lite: interrupted\n",
        ),
        (  # the grading command: torch and numpy import for seconds
            "revo_lite.teaching.grade",
            ["revo-lite-grade", "grade", "{out}", "--out", "{out}.csv"],
            "grade_main",
            "grade: interrupted: every sandbox killed, nothing written\n",
        ),
    ],
    ids=["revo-lite", "revo-lite-grade"],
)
def test_sigterm_while_a_command_imports_is_one_line_and_rc_130(
    tmp_path, module, argv, entry, message
):
    """SIGTERM while the command's module imports: the launcher turns it into the same one
    line and rc 130 as later, not a silent death (rc 143), and nothing is written. In a
    child process: the signal arrives exactly when `module` starts importing."""
    import subprocess
    import sys

    child = f"""
import builtins, os, signal, sys
real_import = builtins.__import__
def import_then_sigterm(name, *args, **kwargs):
    if name == {module!r}:
        os.kill(os.getpid(), signal.SIGTERM)
    return real_import(name, *args, **kwargs)
builtins.__import__ = import_then_sigterm
import revo_lite_launcher
sys.argv = [a.format(out=sys.argv[1]) for a in {argv!r}]
sys.exit(revo_lite_launcher.{entry}())
"""
    out = tmp_path / "rp"
    done = subprocess.run(
        [sys.executable, "-c", child, str(out)], capture_output=True, text=True, timeout=120
    )
    assert (done.returncode, done.stderr) == (130, message)
    assert not out.exists() and not Path(f"{out}.csv").exists()


def test_the_command_is_the_launcher():
    import tomllib

    scripts = tomllib.loads((Path(__file__).parents[1] / "pyproject.toml").read_text())
    assert scripts["project"]["scripts"]["revo-lite"] == "revo_lite_launcher:main"
    assert scripts["project"]["scripts"]["revo-lite-grade"] == "revo_lite_launcher:grade_main"


# --- the learner's options: bounded, consistent, and checked again in every checkpoint -------


@pytest.mark.parametrize(
    "fields, message",
    [
        ({"replay_alpha": 1.01}, r"replay_alpha must be a finite real number in \[0, 1\]"),
        ({"replay_alpha": 50.0}, "replay_alpha"),
        ({"replay_alpha": 1e308}, "replay_alpha"),
        ({"n_step": 10**9}, r"n_step must be a whole number in \[1, 1000\]"),
        ({"replay_alpha": 0.6, "twin_critics": True}, "TD3 .*twin_critics.* and prioritised"),
        ({"replay_alpha": 0.6, "cost_budget": 0.01}, "cost_budget.* and prioritised replay"),
    ],
)
def test_a_learner_option_out_of_its_range_or_a_combination_not_written_is_refused(fields, message):
    from revo_lite.ddpg import DDPGConfig

    with pytest.raises(ValueError, match=message):
        DDPGConfig(**fields)


@settings(max_examples=200, deadline=None)
@given(
    alpha=st.floats(0.0, 1e3) | st.sampled_from([1.0, 1.5, 50.0, 1e308]),
    beta=st.floats(0.0, 1.0),
    priorities=st.lists(st.floats(1e-6, 1e6), min_size=2, max_size=50),
)
def test_any_accepted_replay_alpha_gives_positive_finite_importance_weights(
    alpha, beta, priorities
):
    """Schaul et al.'s w_i = (N P(i))^-beta / max_j: at alpha >= ~50 the rare transitions'
    weights underflowed to 0 (and their P(i) too): the critic learned nothing, silently."""
    import numpy as np

    from revo_lite.ddpg import DDPGConfig
    from revo_lite.ddpg.extensions.prioritized import PrioritizedReplayBuffer

    try:
        DDPGConfig(replay_alpha=alpha)
    except ValueError:
        assert alpha > 1
        return
    buffer = PrioritizedReplayBuffer(1, 1, len(priorities), n_step=1, gamma=0.99, alpha=alpha)
    for _ in priorities:
        buffer.add(np.zeros(1), np.zeros(1), 0.0, np.zeros(1), False)
    buffer.priority[: len(priorities)] = priorities
    batch = buffer.sample(256, np.random.default_rng(0))
    weight = buffer.weights(batch.index, beta)
    assert np.all(np.isfinite(weight)) and np.all(weight > 0) and np.all(weight <= 1 + 1e-6)


def _agent_with_checkpoints(folder: Path, **fields):
    """A tiny agent of `fields` (on Pendulum) with some transitions, saved as latest.pt and
    previous.pt in `folder`: the two checkpoints of a run."""
    import dataclasses

    import gymnasium as gym
    import numpy as np

    from revo_lite.ddpg import DDPGConfig, make_agent
    from revo_lite.experiments.checkpoints import save_checkpoint

    config = dataclasses.replace(
        DDPGConfig.quick(), hidden_sizes=(8, 8), batch_size=4, buffer_size=64, **fields
    )
    agent = make_agent(config, gym.make("Pendulum-v1"), seed=0)
    for i in range(10):
        agent.buffer.add(np.zeros(3), np.zeros(1), -1.0, np.ones(3), i == 9)
    folder.mkdir(parents=True, exist_ok=True)
    save_checkpoint(agent, folder)
    save_checkpoint(agent, folder)
    return agent


def _edit_checkpoint(path: Path, edit) -> None:
    import torch

    ckpt = torch.load(path, weights_only=True)
    edit(ckpt)
    torch.save(ckpt, path)


LAGRANGIAN_DAMAGE = {
    "a NaN multiplier": lambda c: c["lagrangian"].update(value=float("nan")),
    "an infinite multiplier": lambda c: c["lagrangian"].update(value=float("inf")),
    "a negative multiplier": lambda c: c["lagrangian"].update(value=-5.0),
    "a NaN integral": lambda c: c["lagrangian"].update(integral=float("nan")),
    "a negative integral": lambda c: c["lagrangian"].update(integral=-1.0),
    "a NaN episode cost": lambda c: c["lagrangian"].update(costs=[0.0, float("nan")]),
}
PRIORITY_DAMAGE = {
    "all priorities zero": lambda c: c["buffer"]["priority"].zero_(),
    "a NaN priority": lambda c: c["buffer"]["priority"].__setitem__(3, float("nan")),
    "a negative priority": lambda c: c["buffer"]["priority"].__setitem__(3, -1.0),
    "a NaN largest priority": lambda c: c["buffer"].update(max_priority=float("nan")),
}


@pytest.mark.parametrize(
    "fields, damage, named",
    [({"cost_budget": 0.01}, d, "multiplier") for d in LAGRANGIAN_DAMAGE]
    + [({"replay_alpha": 0.6}, d, "priorit") for d in PRIORITY_DAMAGE],
    ids=[*LAGRANGIAN_DAMAGE, *PRIORITY_DAMAGE],
)
def test_a_checkpoint_with_a_bad_multiplier_or_priorities_falls_back_to_previous_pt(
    tmp_path, fields, damage, named, capsys
):
    from revo_lite.core.files import RunFileError
    from revo_lite.experiments.checkpoints import load_checkpoint

    edit = {**LAGRANGIAN_DAMAGE, **PRIORITY_DAMAGE}[damage]
    folder = tmp_path / "runs" / "revo+a_seed0"
    _agent_with_checkpoints(folder, **fields)
    _edit_checkpoint(folder / "latest.pt", edit)
    capsys.readouterr()
    assert load_checkpoint(folder) is not None  # previous.pt, with a warning
    err = capsys.readouterr().err
    assert "latest.pt is damaged" in err and named in err and err.count("\n") == 1, err
    assert (folder / "latest.pt.damaged").exists()
    _edit_checkpoint(folder / "previous.pt", edit)  # both bad: one line, what to do
    with pytest.raises(RunFileError, match=f"no checkpoint .* loads .*{named}.*--resume"):
        load_checkpoint(folder)
