"""The capstone grader (notebooks/teachers/grade_capstone.py) fails a policy that does not
beat VOD on the teacher's held-out paths, and a shipped policy, copied or nudged, though it
beats VOD; it refuses a file that is no policy, or a method that is not the file's, in one
line with exit code 2."""

from __future__ import annotations

import importlib.util
import json
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest
import torch

from revo_lite import make_env
from revo_lite.ddpg import DDPGConfig, make_agent
from revo_lite.experiments import ExperimentConfig

ROOT = Path(__file__).parents[1]
SCRIPT = ROOT / "notebooks" / "teachers" / "grade_capstone.py"
SHIPPED_REVO_A = ROOT / "revo_lite" / "shipped" / "revo_a_gamma95_avg_n3_roll_seed3_65000.pt"
# 20 paths cannot show 3 % at p < 0.01 (the 90k run's REVO+A: 1.077x, p = 0.048 on these),
# so the tests grade at a low bar: 2 % faster, p < 0.1, failures <= 1 %.
LOW_BAR = ["--seed", "555", "--paths", "20", "--min-gain", "0.02", "--alpha", "0.1"]


def grader():
    spec = importlib.util.spec_from_file_location("grade_capstone", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def graded(capsys, argv) -> tuple[int, dict]:
    rc = grader().main([str(a) for a in argv])
    out = capsys.readouterr().out.strip().splitlines()
    return rc, json.loads(out[-1])


def test_the_shipped_revo_a_beats_the_low_bar_and_fails_as_shipped(capsys):
    rc, r = graded(capsys, [SHIPPED_REVO_A, "--method", "revo+a", *LOW_BAR])
    assert rc == 1 and not r["passed"], r
    assert r["speed_ratio"] >= 1.02 and r["failure_rate"] <= 0.01
    assert r["shipped"] == SHIPPED_REVO_A.name and not r["checks"]["not a shipped policy"]
    others = [ok for name, ok in r["checks"].items() if name != "not a shipped policy"]
    assert all(others), r  # only the copy fails it


def test_a_shipped_actor_nudged_in_a_bare_ddpg_file_fails_as_shipped(tmp_path, capsys):
    """Its weights are not the shipped ones; its actions are, within SHIPPED_ACTION_TOL."""
    saved = torch.load(SHIPPED_REVO_A, weights_only=True)
    cfg = ExperimentConfig.from_dict(saved["config"])
    agent = make_agent(cfg.ddpg, env=make_env("revo+a", cfg.env), seed=0)
    generator = torch.Generator().manual_seed(0)
    nudged = {
        k: v + 0.01 * v.std() * torch.randn(v.shape, generator=generator)
        if v.is_floating_point() and v.numel() > 1
        else v
        for k, v in saved["actor"].items()
    }
    agent.policy_actor.load_state_dict(nudged)
    agent.save(tmp_path / "agent.pt")
    argv = [tmp_path / "agent.pt", "--method", "revo+a", "--preset", "gamma95_avg_n3_roll"]
    rc, r = graded(capsys, [*argv, *LOW_BAR])
    assert rc == 1 and r["shipped"] == SHIPPED_REVO_A.name, r
    assert 0 < r["action_gap_to_nearest"] < grader().SHIPPED_ACTION_TOL


def test_a_shipped_revo_a_file_graded_as_revo_is_refused(capsys):
    rc = grader().main([str(SHIPPED_REVO_A), "--method", "revo", *LOW_BAR])
    err = capsys.readouterr().err
    assert rc == 2 and err == (
        f"grade_capstone: error: {SHIPPED_REVO_A} holds a revo+a policy, not revo: grade it "
        "without --method (or with --method revo+a)\n"
    )


def test_a_prior_other_than_the_papers_vod_fails_unless_allowed(capsys):
    identified = SHIPPED_REVO_A.with_name("revo_a_identified_prior_seed1_70000.pt")
    rc, r = graded(capsys, [identified, "--method", "revo+a", *LOW_BAR])
    assert rc == 1 and not r["checks"]["prior: the paper's VOD"], r
    assert r["speed_ratio"] >= 1.02  # fast, but over another VOD than the one it is graded by


def test_a_random_initialised_policy_fails(tmp_path, capsys):
    agent = make_agent(DDPGConfig.quick(), make_env("revo"), seed=0)
    agent.save(tmp_path / "agent.pt")
    argv = [tmp_path / "agent.pt", "--method", "revo", "--preset", "smoke", *LOW_BAR]
    rc, r = graded(capsys, argv)
    assert rc == 1 and not r["passed"] and r["shipped"] is None
    assert r["speed_ratio"] < 0.5 or r["failure_rate"] > 0.5, r  # it crawls or crashes


def test_a_train_run_and_its_latest_checkpoint_are_graded_like_vod(finished_run, capsys):
    # A 200-update REVO+A is VOD plus a near-zero actor: it cannot be 3 % faster.
    rc, r = graded(capsys, [finished_run, "--seed", "555", "--paths", "20"])
    assert rc == 1 and r["method"] == "revo+a" and "seed 0 @" in r["submission"]
    assert 0.95 < r["speed_ratio"] < 1.03, r
    latest = finished_run / "runs" / "revo+a_seed0" / "latest.pt"
    rc, r2 = graded(capsys, [latest, "--seed", "555", "--paths", "20"])
    assert rc == 1 and r2["method"] == "revo+a" and "200 updates" in r2["submission"]


def test_bad_input_is_one_line_and_exit_code_2(tmp_path, capsys):
    assert grader().main([str(tmp_path / "missing.pt"), "--seed", "1"]) == 2
    agent = make_agent(DDPGConfig.quick(), make_env("revo"), seed=0)
    agent.save(tmp_path / "agent.pt")
    assert grader().main([str(tmp_path / "agent.pt"), "--seed", "1"]) == 2  # no --method
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 2 and all(line.startswith("grade_capstone: error:") for line in err)


def crafted_files(folder: Path) -> dict[str, Path]:
    """Files that are no policy: empty, garbage, crafted dicts, an unknown config key."""
    saved = torch.load(SHIPPED_REVO_A, weights_only=True)
    files = {"empty": b"", "garbage": bytes(range(256)) * 4}
    out = {}
    for name, data in files.items():
        out[name] = folder / f"{name}.pt"
        out[name].write_bytes(data)
    crafted = {
        "a_list": [1, 2, 3],
        "actor_not_tensors": {
            "actor": {"net.0.weight": 3},
            "source": "x",
            "config": saved["config"],
        },
        "actor_of_other_shape": {
            "actor": {"net.0.weight": torch.zeros(2, 2)},
            "source": "preset x, revo+a_seed0, 1 updates",
            "config": saved["config"],
        },
        "unknown_config_key": {**saved, "config": {**saved["config"], "speed_bonus": 2.0}},
        "config_not_a_dict": {**saved, "config": 7},
    }
    for name, value in crafted.items():
        out[name] = folder / f"{name}.pt"
        torch.save(value, out[name])
    return out


def test_a_file_that_is_no_policy_is_one_line_and_exit_code_2(tmp_path, capsys):
    for name, path in crafted_files(tmp_path).items():
        rc = grader().main([str(path), "--method", "revo+a", "--seed", "1"])
        err = capsys.readouterr().err
        assert rc == 2 and err.startswith("grade_capstone: error: "), (name, err)
        assert err.count("\n") == 1, (name, err)


def test_an_unknown_config_key_is_named(tmp_path, capsys):
    path = crafted_files(tmp_path)["unknown_config_key"]
    assert grader().main([str(path), "--seed", "1"]) == 2
    assert (
        capsys.readouterr().err
        == f"grade_capstone: error: {path}: unknown config key 'speed_bonus'\n"
    )


@pytest.mark.parametrize(
    "option", [["--paths", "1"], ["--seed", "-1"], ["--alpha", "2"], ["--min-gain", "nan"]]
)
def test_a_bad_option_is_one_line_and_exit_code_2(capsys, option):
    argv = [str(SHIPPED_REVO_A), "--seed", "1", *option]
    assert grader().main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("grade_capstone: error: argument ") and err.count("\n") == 1


@pytest.mark.slow
def test_sigterm_ends_the_capstone_grader_in_one_line_with_code_130():
    proc = subprocess.Popen(
        [sys.executable, str(SCRIPT), str(SHIPPED_REVO_A), "--seed", "1", "--paths", "1000"],
        stdout=subprocess.PIPE,
        stderr=subprocess.PIPE,
        text=True,
        env={**__import__("os").environ, "PYTHONPATH": str(ROOT)},
    )
    for _ in range(600):  # until its SIGTERM handler is set (past the imports), then a bit
        caught = Path(f"/proc/{proc.pid}/status").read_text().split("SigCgt:")[1].split()[0]
        if int(caught, 16) & 1 << (signal.SIGTERM - 1):
            break
        time.sleep(0.1)
    time.sleep(2)
    proc.send_signal(signal.SIGTERM)
    out, err = proc.communicate(timeout=30)
    assert proc.returncode == 130 and err == "grade_capstone: interrupted\n", err
