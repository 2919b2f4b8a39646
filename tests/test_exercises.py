"""Every exercise checker accepts the teacher's solution and rejects a wrong answer."""

import importlib.util
import math
from pathlib import Path

import numpy as np
import pytest

from revo_lite.teaching import exercises

SOLUTIONS = Path(__file__).parents[1] / "notebooks" / "exercises" / "solutions.py"


def load_solutions():
    spec = importlib.util.spec_from_file_location("solutions", SOLUTIONS)
    module = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(module)
    return module


S = load_solutions()

CASES = [
    # (checker, solution, a plausible wrong answer a student might write)
    ("curvature", S.curvature, lambda pts: np.abs(S.curvature(pts))),  # lost the sign
    (
        "velocity_limit",
        S.velocity_limit,
        lambda k, p: np.minimum(np.sqrt(p.mu * 9.81 / np.maximum(np.abs(k), 1e-12)), p.v_max_mps),
    ),
    (
        "backward_pass",
        S.backward_pass,
        lambda v, ds, a: np.minimum(
            v, np.sqrt(v[-1] ** 2 + 2 * a * np.cumsum(ds[::-1])[::-1].tolist() + [0.0])
        ),
    ),  # ignores the limits further ahead
    ("pure_pursuit", S.pure_pursuit, lambda al, ld, L: math.atan(L * math.sin(al) / ld)),
    ("critic_target", S.critic_target, lambda r, d, q, g: r + g * q),  # bootstraps terminals
    (
        "soft_update",
        S.soft_update,
        lambda t, n, tau: [  # copies instead of blending
            p.data.copy_(q.data) for p, q in zip(t.parameters(), n.parameters(), strict=True)
        ],
    ),
    ("revo_a_action", S.revo_a_action, lambda t, a, k: t + k * a),  # forgot the clip
    ("revo_a_action", S.revo_a_action, lambda t, a, k: max(-1, min(1, t + a))),  # forgot k
]


@pytest.mark.parametrize(
    "name, solution, wrong", CASES, ids=[f"{c[0]}-{i}" for i, c in enumerate(CASES)]
)
def test_checker_accepts_the_solution_and_rejects_a_wrong_answer(name, solution, wrong, capsys):
    checker = exercises.ALL_CHECKERS[name]
    assert checker(solution) is True
    assert "[PASS]" in capsys.readouterr().out
    assert checker(wrong) is False
    out = capsys.readouterr().out
    assert "[FAIL]" in out and ("expected" in out or "raised" in out)


def test_a_stub_is_reported_as_not_implemented(capsys):
    def stub(*args):
        raise NotImplementedError

    for checker in exercises.ALL_CHECKERS.values():
        assert checker(stub) is False
    assert capsys.readouterr().out.count("not implemented") == len(exercises.ALL_CHECKERS)


def test_there_are_at_least_six_exercises():
    assert len(exercises.ALL_CHECKERS) >= 6
