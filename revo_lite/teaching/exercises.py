"""Auto-checked classroom exercises (``notebooks/exercises/exercises.ipynb``).

Each exercise is one function the student writes. Its checker calls it on a list of small
inputs - a few hand-picked ones first, then random ones - compares the output with
revo_lite's reference and prints one verdict, ``[PASS]`` or ``[FAIL]``. It never raises:
a failing check ends its notebook cell cleanly and returns False (True when it passed).

A ``[FAIL]`` verdict is reproducible and, where it can be, explained:

- ``call:`` is the failing call, ready to paste into a cell: the input is printed in full
  (numbers rounded to 1-3 decimals when they are drawn, so they print exactly). For the soft
  update, whose input is two networks, it reads ``soft_update(*check.case("soft_update", 3))``:
  ``case(name, i, seed)`` regenerates the i-th input of any exercise (random cases come from
  ``np.random.default_rng([seed, i])``). ``check`` is how the notebook imports this module.
- ``hint:`` names a common mistake when the output equals what that mistake gives on this
  input (a flipped sign, degrees for radians, truncation taken for termination, ...) or when
  the error raised is the one that mistake causes; otherwise a generic hint.

A right output is not enough: the function must leave its inputs as they were (only the
soft update's target network is meant to change) and return the type asked (a tensor for the
critic target). The package's own function is no answer, nor is a function that calls it.

The same check grades: an exercise scores its points exactly when its checker passes
(`revo_lite.teaching.grading`), so a notebook's ``[PASS]`` is that exercise's full marks.

This module is the index: the engine is `revo_lite.teaching.checking`, the exercises
themselves (reference answers, cases, mistakes) are in `exercises_vehicle` (1-4) and
`exercises_learning` (5-7), and `revo_lite.teaching.grading` turns the checks into points.

| exercise          | lesson   | the student writes                                      |
|-------------------|----------|---------------------------------------------------------|
| 1. curvature      | Lesson 1 | signed Menger curvature of a polyline, kappa_i          |
| 2. velocity limit | Lesson 2 | v_lim(kappa) = min(sliding, rollover, roll limit, v_max) |
| 3. backward pass  | Lesson 2 | VOD's backward pass, v_i^2 = min(v_lim^2, v_{i+1}^2 + 2 a ds) |
| 4. pure pursuit   | Lesson 1 | steering delta = atan(2 L sin(alpha) / L_d)             |
| 5. critic target  | Lesson 3 | y = r + gamma (1 - terminated) Q'; truncated bootstraps |
| 6. soft update    | Lesson 3 | theta' <- tau theta + (1 - tau) theta'                  |
| 7. REVO+A action  | Lesson 4 | clip(tau_VOD + k a, -1, 1)                              |
"""

from __future__ import annotations

from collections.abc import Callable

from revo_lite.teaching import checking
from revo_lite.teaching.checking import (  # noqa: F401 - the public names of this module
    GENERIC_HINT,
    TRACEBACK_HINT,
    Exercise,
    Mistake,
    Verdict,
    call_line,
)
from revo_lite.teaching.exercises_learning import (  # noqa: F401
    CRITIC_TARGET,
    REVO_A_ACTION,
    SOFT_UPDATE,
    critic_target_reference,
    revo_a_action_reference,
    soft_update_reference,
)
from revo_lite.teaching.exercises_vehicle import (  # noqa: F401
    BACKWARD_PASS,
    CURVATURE,
    PURE_PURSUIT,
    VELOCITY_LIMIT,
    backward_pass_reference,
    curvature_reference,
    pure_pursuit_reference,
    velocity_limit_reference,
)

EXERCISES = {
    ex.name: ex
    for ex in (
        CURVATURE,
        VELOCITY_LIMIT,
        BACKWARD_PASS,
        PURE_PURSUIT,
        CRITIC_TARGET,
        SOFT_UPDATE,
        REVO_A_ACTION,
    )
}


def case(name: str, i: int, seed: int = 0) -> tuple:
    """The input of case `i` of exercise `name`: a hand-picked one, then random ones."""
    return checking.case(EXERCISES[name], i, seed)


def check_exercise(name: str, fn: Callable, seed: int = 0) -> bool:
    """Run `fn` on every case of exercise `name`; print [PASS] or the first failure."""
    passed, text = checking.verdict(EXERCISES[name], fn, seed)
    print(text)
    return passed


def check_curvature(fn, seed: int = 0) -> bool:
    """Exercise 1: `fn(points (N, 2)) -> kappa (N,)`, see `curvature_reference`."""
    return check_exercise("curvature", fn, seed)


def check_velocity_limit(fn, seed: int = 0) -> bool:
    """Exercise 2: `fn(kappa (N,), params) -> v_lim (N,)`, see `velocity_limit_reference`."""
    return check_exercise("velocity_limit", fn, seed)


def check_backward_pass(fn, seed: int = 0) -> bool:
    """Exercise 3: `fn(v_limit (N,), ds (N-1,), a_brake) -> v (N,)`, see
    `backward_pass_reference`."""
    return check_exercise("backward_pass", fn, seed)


def check_pure_pursuit(fn, seed: int = 0) -> bool:
    """Exercise 4: `fn(alpha [rad], lookahead [m], wheelbase [m]) -> delta [rad]`."""
    return check_exercise("pure_pursuit", fn, seed)


def check_critic_target(fn, seed: int = 0) -> bool:
    """Exercise 5: `fn(reward, terminated, truncated, next_q, gamma) -> y`, tensors (B,)."""
    return check_exercise("critic_target", fn, seed)


def check_soft_update(fn, seed: int = 0) -> bool:
    """Exercise 6: `fn(target_net, net, tau)` updates target_net in place."""
    return check_exercise("soft_update", fn, seed)


def check_revo_a_action(fn, seed: int = 0) -> bool:
    """Exercise 7: `fn(tau_vod, a_agent, k) -> tau`, see `revo_a_action_reference`."""
    return check_exercise("revo_a_action", fn, seed)


ALL_CHECKERS = {
    "curvature": check_curvature,
    "velocity_limit": check_velocity_limit,
    "backward_pass": check_backward_pass,
    "pure_pursuit": check_pure_pursuit,
    "critic_target": check_critic_target,
    "soft_update": check_soft_update,
    "revo_a_action": check_revo_a_action,
}
