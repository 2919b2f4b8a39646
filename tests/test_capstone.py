"""The capstone grader (notebooks/teachers/grade_capstone.py) passes a policy that beats VOD
and fails one that does not, on the teacher's held-out paths."""

from __future__ import annotations

import importlib.util
import json
from pathlib import Path

from revo_lite import make_env
from revo_lite.ddpg import DDPGConfig, make_agent

ROOT = Path(__file__).parents[1]
SCRIPT = ROOT / "notebooks" / "teachers" / "grade_capstone.py"
SHIPPED_REVO_A = ROOT / "revo_lite" / "shipped" / "revo_a_gamma95_avg_n3_roll_seed3_65000.pt"
# 20 paths cannot show 3 % at p < 0.01 (the shipped REVO+A: 1.077x, p = 0.048 on these),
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


def test_the_shipped_revo_a_passes_a_low_bar_on_20_held_out_paths(capsys):
    rc, r = graded(capsys, [SHIPPED_REVO_A, "--method", "revo+a", *LOW_BAR])
    assert rc == 0 and r["passed"], r
    assert r["speed_ratio"] >= 1.02 and r["failure_rate"] <= 0.01
    assert r["shipped"] == SHIPPED_REVO_A.name  # named, so that a teacher sees a copy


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
