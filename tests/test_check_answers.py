"""notebooks/teachers/check_answers.py: its options are checked before anything is computed."""

from __future__ import annotations

import os
import re
import subprocess
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
SCRIPT = ROOT / "notebooks" / "teachers" / "check_answers.py"


def run(*args: str) -> subprocess.CompletedProcess:
    env = {**os.environ, "PYTHONPATH": str(ROOT)}
    return subprocess.run(
        [sys.executable, str(SCRIPT), *args], capture_output=True, text=True, env=env, timeout=120
    )


def load_script():
    """check_answers.py as a module (its functions, without running it)."""
    import importlib.util

    spec = importlib.util.spec_from_file_location("check_answers", SCRIPT)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


def test_help_prints_the_usage_and_recomputes_nothing():
    done = run("--help")
    assert done.returncode == 0
    assert "usage: check_answers.py" in done.stdout and "--all" in done.stdout
    assert "==" not in done.stdout  # no answer ran


def test_a_misspelled_option_is_one_line_naming_it_with_exit_code_2():
    done = run("--alll")
    assert done.returncode == 2
    assert done.stdout == ""
    assert done.stderr.count("\n") == 1 and "--alll" in done.stderr


def test_an_option_it_does_not_have_is_named_even_with_a_negative_value():
    done = run("--seed", "-1")
    assert done.returncode == 2 and done.stdout == ""
    assert done.stderr.count("\n") == 1 and "--seed" in done.stderr


def test_an_unknown_answer_id_is_refused_before_any_answer_runs():
    done = run("L1-Q1", "L9-Q9")
    assert done.returncode == 2 and done.stdout == ""
    assert "L9-Q9" in done.stderr and "--list" in done.stderr


def check_yourself_questions(lesson: Path) -> int:
    """How many numbered questions the lesson's "Check yourself." block has."""
    block = lesson.read_text().split("**Check yourself.**")[1].split("**Further reading.**")[0]
    return len(re.findall(r"^# (\d+)\. ", block, re.MULTILINE))


def test_the_guide_answers_every_check_yourself_question_and_counts_them_right():
    answers = (ROOT / "notebooks" / "teachers" / "answers.md").read_text()
    total = 0
    for n, lesson in enumerate(sorted((ROOT / "notebooks").glob("0[1-4]_*.py")), start=1):
        questions = check_yourself_questions(lesson)
        assert questions >= 4, lesson.name
        total += questions
        for q in range(1, questions + 1):
            assert f"**L{n}-Q{q}." in answers, f"answers.md has no answer to L{n}-Q{q}"
    guide = (ROOT / "notebooks" / "TEACHERS.md").read_text()
    assert f'"check yourself" question ({total})' in guide


def test_l3_q5_prints_the_discount_below_which_the_guide_says_the_policy_is_reckless():
    done = run("L3-Q5")
    assert done.returncode == 0
    assert "turns reckless below gamma = 0.062" in done.stdout
    assert "gamma 0.05: speed 3 000-xxxx0000" in done.stdout  # holds in cells 1-2 at speed 3
    answers = (ROOT / "notebooks" / "teachers" / "answers.md").read_text()
    assert "The switch lies at gamma = 0.062" in answers


def test_a_copy_of_the_agent_module_builds_and_updates_as_lesson_3s_homework_asks():
    """Homework L3 (a) plants a bug in a copy of revo_lite/ddpg/agent.py; check_answers does
    the same (`planted`). The copy's DDPG must run the plain config like the package's."""
    import gymnasium as gym

    from revo_lite.ddpg import DDPGConfig

    check_answers = load_script()
    CopiedDDPG = check_answers.planted([])  # a copy without a bug
    env = gym.make("Pendulum-v1")
    agent = CopiedDDPG.from_env(env, DDPGConfig.quick(), seed=0)
    obs, _ = env.reset(seed=0)
    for _ in range(agent.config.batch_size):
        action = agent.random_action()
        next_obs, r, term, _, _ = env.step(action)
        agent.buffer.add(obs, agent.env_to_unit(action), r, next_obs, term)
        obs = next_obs
    losses = agent.update(agent.buffer.sample(agent.config.batch_size, agent.rng))
    assert set(losses) >= {"critic_loss", "actor_loss"}


def test_every_planted_bug_finds_the_line_it_changes_in_the_agent_module_once():
    """The guide's bug hunts (L3-HWa, L3-Q3) rewrite lines of revo_lite/ddpg/agent.py: when
    the agent changes, each rewrite must still find its line, or its answer is stale."""
    check_answers = load_script()
    bugs = {**check_answers.BUGS, **check_answers.FREEZE_BUGS}
    assert len(bugs) == 8
    for name, subs in bugs.items():
        assert check_answers.planted(subs).__name__ == "DDPG", name  # `planted` asserts each once


def test_a_critic_of_shape_b_by_1_broadcasts_and_changes_one_update_once_its_assert_is_gone():
    """L3-HWa's table: the planted [B, 1] critic (a [K, B, 1] Q against the [K, B] target)
    is caught by the package's shape assert, and without it by section 7's bitwise check;
    the copy without a bug passes that check."""
    check_answers = load_script()
    bugs = check_answers.BUGS
    assert check_answers.section5_check(check_answers.planted([])) == "bitwise equal"
    assert check_answers.section5_check(check_answers.planted(bugs["critic [B, 1]"])) == (
        "raises AssertionError"
    )
    deleted = check_answers.planted(bugs["critic [B, 1], shape assert deleted"])
    every_network = "differs in critic, actor, critic_targ, actor_targ"
    assert check_answers.section5_check(deleted) == every_network
