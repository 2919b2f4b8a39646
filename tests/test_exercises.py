"""The exercise checkers pass the teacher's solutions, reject wrong answers with the hint of
their mistake, and print a failing call that reproduces the failure."""

import contextlib
import copy
import importlib
import importlib.util
import io
import math
import re

import jupytext
import numpy as np
import pytest
import torch
from exercise_helpers import EXERCISES_DIR, load_solutions

from revo_lite import VehicleParams
from revo_lite.teaching import exercises, grading

S = load_solutions()


# --- Wrong answers a student might write, one per known mistake ----------------------------


def _zero_ends(points):
    kappa = S.curvature(points)
    kappa[0] = kappa[-1] = 0.0
    return kappa


def _v_lim(kappa, params, alpha_max, signed=False, cap=True, only_sliding=False, roll=True):
    a_lat = params.mu * 9.81
    if not only_sliding:
        a_lat = min(a_lat, params.tipover_accel_mps2)
    if not only_sliding and roll:
        a_lat = min(a_lat, alpha_max / params.roll_gradient_rad_per_mps2)
    with np.errstate(divide="ignore", invalid="ignore"):
        v = np.sqrt(a_lat / (kappa if signed else np.abs(kappa)))
    return np.minimum(v, params.v_max_mps) if cap else v


def _v_lim_cap_on_straights_only(kappa, params):
    a_lat = min(
        params.mu * 9.81,
        params.tipover_accel_mps2,
        params.alpha_max_rad / params.roll_gradient_rad_per_mps2,
    )
    # the mistake: v_max only where sqrt(a / |kappa|) is infinite, not on gentle curves
    return np.array([params.v_max_mps if k == 0 else math.sqrt(a_lat / abs(k)) for k in kappa])


def _v_lim_paper_numbers(kappa, params, track=None, height=None, roll_gradient=None, v_max=None):
    """A velocity limit that takes some of the vehicle's numbers from the paper's car (2.1 m,
    0.9 m, 30 m/s, the default roll gradient) instead of `params`: the mistake."""
    track = params.track_m if track is None else track
    height = params.cg_height_m if height is None else height
    g_phi = params.roll_gradient_rad_per_mps2 if roll_gradient is None else roll_gradient
    v_max = params.v_max_mps if v_max is None else v_max
    a_lat = min(params.mu * 9.81, 9.81 * track / (2 * height), params.alpha_max_rad / g_phi)
    with np.errstate(divide="ignore"):
        return np.minimum(np.sqrt(a_lat / np.abs(kappa)), v_max)


def _backward(v_limit, ds, a_brake, factor=2.0, from_limit=False):
    v = np.array(v_limit, dtype=float)
    for i in range(len(v) - 2, -1, -1):
        ahead = v_limit[i + 1] if from_limit else v[i + 1]
        v[i] = min(v[i], math.sqrt(ahead**2 + factor * a_brake * ds[i]))
    return v


def _forward(v_limit, ds, a_brake):
    v = np.array(v_limit, dtype=float)
    for i in range(1, len(v)):
        v[i] = min(v[i], math.sqrt(v[i - 1] ** 2 + 2 * a_brake * ds[i - 1]))
    return v


def _soft_swapped(target, net, tau):
    with torch.no_grad():
        for t, p in zip(target.parameters(), net.parameters(), strict=True):
            t.mul_(tau).add_((1 - tau) * p)


def _soft_copy(target, net, tau):
    with torch.no_grad():
        for t, p in zip(target.parameters(), net.parameters(), strict=True):
            t.copy_(p)


def _soft_rebinds(target, net, tau):
    for t, p in zip(target.parameters(), net.parameters(), strict=True):
        t = tau * p + (1 - tau) * t  # noqa: F841, PLW2901 - the mistake: rebinds a name


def _soft_returns_new(target, net, tau):
    new = copy.deepcopy(target)  # the mistake: a new network, the target left as it was
    with torch.no_grad():
        for t, p in zip(new.parameters(), net.parameters(), strict=True):
            t.mul_(1 - tau).add_(tau * p)
    return new


def _backward_in_place(v_limit, ds, a_brake):
    v = v_limit  # the mistake: a second name for the caller's array, not a copy
    for i in range(len(v) - 2, -1, -1):
        v[i] = min(v[i], math.sqrt(v[i + 1] ** 2 + 2 * a_brake * ds[i]))
    return v


def _backward_in_place_minimum(v_limit, ds, a_brake):
    for i in range(len(v_limit) - 2, -1, -1):  # the mistake: writes into the caller's array
        v_limit[i] = min(v_limit[i], math.sqrt(v_limit[i + 1] ** 2 + 2 * a_brake * ds[i]))
    return v_limit.copy()


def _critic_in_place(r, d, t, q, g):
    r += g * (1 - d) * q  # the mistake: adds into the caller's reward tensor
    return r


def _soft_scales_online(target, net, tau):
    with torch.no_grad():
        for t, p in zip(target.parameters(), net.parameters(), strict=True):
            t.mul_(1 - tau).add_(p.mul_(tau))  # the mistake: p.mul_ scales the online p


def _soft_through_online(target, net, tau):
    with torch.no_grad():
        for t, p in zip(target.parameters(), net.parameters(), strict=True):
            p.mul_(tau).add_((1 - tau) * t)  # the mistake: the blend computed in p...
            t.copy_(p)  # ...then copied: the target is right, the online network lost


def _backward_end_zero(v_limit, ds, a_brake):
    v = np.array(v_limit, dtype=float)
    v[-1] = 0.0  # the mistake: the end speed hard-coded
    return _backward(v, ds, a_brake)


def _soft_without_no_grad(target, net, tau):
    for t, p in zip(target.parameters(), net.parameters(), strict=True):
        t.mul_(1 - tau).add_(tau * p)


WRONG = [
    # (exercise, the mistake it makes, the wrong answer)
    ("curvature", "unsigned", lambda p: np.abs(S.curvature(p))),
    ("curvature", "sign_flipped", lambda p: -S.curvature(p)),
    ("curvature", "factor_2", lambda p: S.curvature(p) / 2),
    ("curvature", "ends", _zero_ends),
    ("velocity_limit", "no_v_max", lambda k, p: _v_lim(k, p, p.alpha_max_rad, cap=False)),
    ("velocity_limit", "signed", lambda k, p: _v_lim(k, p, p.alpha_max_rad, signed=True)),
    ("velocity_limit", "degrees", lambda k, p: _v_lim(k, p, p.alpha_max_deg)),
    ("velocity_limit", "only_sliding", lambda k, p: _v_lim(k, p, 0.0, only_sliding=True)),
    ("velocity_limit", "no_roll_limit", lambda k, p: _v_lim(k, p, 0.0, roll=False)),
    ("velocity_limit", "v_max_only_on_straights", _v_lim_cap_on_straights_only),
    (
        "velocity_limit",
        "paper_rollover",
        lambda k, p: _v_lim_paper_numbers(k, p, track=2.1, height=0.9),
    ),
    (
        "velocity_limit",
        "paper_roll_gradient",
        lambda k, p: _v_lim_paper_numbers(
            k, p, roll_gradient=VehicleParams().roll_gradient_rad_per_mps2
        ),
    ),
    ("velocity_limit", "paper_v_max", lambda k, p: _v_lim_paper_numbers(k, p, v_max=30.0)),
    ("backward_pass", "in_place", _backward_in_place),
    ("backward_pass", "in_place", _backward_in_place_minimum),
    ("backward_pass", "end_zero", _backward_end_zero),
    ("backward_pass", "factor_2", lambda v, ds, a: _backward(v, ds, a, factor=1.0)),
    ("backward_pass", "forward", _forward),
    ("backward_pass", "limit_ahead", lambda v, ds, a: _backward(v, ds, a, from_limit=True)),
    ("pure_pursuit", "factor_2", lambda al, ld, L: math.atan(L * math.sin(al) / ld)),
    ("pure_pursuit", "arcsin", lambda al, ld, L: math.asin(2 * L * math.sin(al) / ld)),
    ("pure_pursuit", "degrees", lambda al, ld, L: math.degrees(S.pure_pursuit(al, ld, L))),
    (
        "critic_target",
        "truncated_as_terminal",
        lambda r, d, t, q, g: r + g * (1 - torch.clamp(d + t, max=1.0)) * q,
    ),
    ("critic_target", "no_mask", lambda r, d, t, q, g: r + g * q),
    ("critic_target", "mask_flipped", lambda r, d, t, q, g: r + g * d * q),
    ("critic_target", "python_logic", lambda r, d, t, q, g: r + g * (1 - (d or t)) * q),
    ("critic_target", "sum_of_flags", lambda r, d, t, q, g: r + g * (1 - (d + t)) * q),
    ("critic_target", "flags_swapped", lambda r, d, t, q, g: r + g * (1 - t) * q),
    ("critic_target", "column", lambda r, d, t, q, g: (r + g * (1 - d) * q).unsqueeze(-1)),
    ("critic_target", "numpy", lambda r, d, t, q, g: (r + g * (1 - d) * q).numpy()),
    (
        "critic_target",
        "numpy",
        lambda r, d, t, q, g: r.numpy() + g * (1 - d.numpy()) * q.numpy(),
    ),
    (
        "critic_target",
        "list",
        lambda r, d, t, q, g: [float(r[i] + g * (1 - d[i]) * q[i]) for i in range(len(r))],
    ),
    ("critic_target", "list", lambda r, d, t, q, g: (r + g * (1 - d) * q).tolist()),
    ("critic_target", "in_place", _critic_in_place),
    ("soft_update", "swapped", _soft_swapped),
    ("soft_update", "hard_copy", _soft_copy),
    ("soft_update", "unchanged", _soft_rebinds),
    ("soft_update", "unchanged", _soft_returns_new),
    ("soft_update", "no_grad", _soft_without_no_grad),
    ("soft_update", "online_changed", _soft_scales_online),
    ("soft_update", "online_changed", _soft_through_online),
    ("revo_a_action", "no_clip", lambda t, a, k: t + k * a),
    ("revo_a_action", "no_authority", lambda t, a, k: max(-1.0, min(1.0, t + a))),
    ("revo_a_action", "clipped_correction", lambda t, a, k: t + max(-1.0, min(1.0, k * a))),
]
WRONG_IDS = [f"{name}-{mistake}-{i}" for i, (name, mistake, _) in enumerate(WRONG)]


def hint_of(name, mistake):
    (hint,) = {m.hint for m in exercises.EXERCISES[name].mistakes if m.name == mistake}
    return hint


def parse_failure(out):
    """The case index and the call line of a [FAIL] verdict."""
    i = int(re.search(r"^\[FAIL\] .*, case (\d+):", out, re.M).group(1))
    call = re.search(r"^  call: +(.*)$", out, re.M).group(1)
    return i, call


def same_input(a, b):
    if isinstance(a, torch.nn.Module):
        return all(torch.equal(p, q) for p, q in zip(a.parameters(), b.parameters(), strict=True))
    if isinstance(a, torch.Tensor):
        return a.dtype == b.dtype and torch.equal(a, b)
    if isinstance(a, np.ndarray):
        return a.dtype == b.dtype and np.array_equal(a, b)
    return type(a) is type(b) and a == b


# --- Tests --------------------------------------------------------------------------------


@pytest.mark.parametrize("name", list(exercises.ALL_CHECKERS))
def test_the_teachers_solution_passes_its_checker(name, capsys):
    assert exercises.ALL_CHECKERS[name](getattr(S, name)) is True
    assert capsys.readouterr().out.startswith("[PASS]")


@pytest.mark.parametrize("name, mistake, wrong", WRONG, ids=WRONG_IDS)
def test_a_wrong_answer_is_rejected_with_the_hint_for_its_mistake(name, mistake, wrong, capsys):
    assert exercises.ALL_CHECKERS[name](wrong) is False
    out = capsys.readouterr().out
    assert out.startswith("[FAIL]")
    assert f"  hint:     {hint_of(name, mistake)}\n" in out
    assert out.count("hint:") == 1, "one mistake, one hint"
    assert "..." not in out, "the verdict shortens nothing"


def test_every_hint_is_exercised_by_a_wrong_answer():
    declared = {(name, m.name) for name, ex in exercises.EXERCISES.items() for m in ex.mistakes}
    assert declared == {(name, mistake) for name, mistake, _ in WRONG}
    assert {name for name, _ in declared} == set(exercises.ALL_CHECKERS), "a hint per exercise"


@pytest.mark.parametrize("name, mistake, wrong", WRONG, ids=WRONG_IDS)
def test_the_printed_call_reproduces_the_failure(name, mistake, wrong, capsys):
    ex = exercises.EXERCISES[name]
    exercises.ALL_CHECKERS[name](wrong)
    out = capsys.readouterr().out
    i, call = parse_failure(out)

    def capture(*args):
        return args

    # What the student pastes into a cell, with `capture` in place of their function:
    namespace = {"np": np, "torch": torch, "VehicleParams": VehicleParams, "check": exercises}
    args = eval(call, namespace | {call.split("(")[0]: capture})
    assert all(same_input(a, b) for a, b in zip(args, exercises.case(name, i), strict=True))
    raised = re.search(r"raised (\w+):", out)
    changed = re.search(r"changed its argument `(\w+)`", out)
    returned = re.search(r"returned a ([\w.]+) where a ([\w.]+) is asked", out)
    if raised:
        with pytest.raises(Exception) as error:
            ex.call(wrong, args)
        assert type(error.value).__name__ == raised.group(1)
    elif changed:  # the pasted call changes that argument of the student's own input
        k = ex.arg_names.index(changed.group(1))
        before = copy.deepcopy(args)
        wrong(*args)
        assert not same_input(args[k], before[k])
    elif returned:
        assert type(ex.call(wrong, args)).__name__ == returned.group(1).split(".")[-1]
    else:
        expected = np.asarray(ex.call(ex.reference, args), dtype=float)
        got = np.asarray(ex.call(wrong, args), dtype=float)
        assert not np.allclose(got, expected, rtol=ex.rtol, atol=ex.atol, equal_nan=True)


def test_a_wrong_answer_no_mistake_explains_gets_the_generic_hint(capsys):
    assert exercises.check_curvature(lambda p: np.ones(len(p))) is False
    assert exercises.GENERIC_HINT in capsys.readouterr().out


def test_a_missing_return_is_named(capsys):
    def curvature(points):
        S.curvature(points)

    assert exercises.check_curvature(curvature) is False
    assert "returned None" in capsys.readouterr().out


def test_an_error_is_reported_with_its_message_and_the_call_to_reproduce_it(capsys):
    def pure_pursuit(alpha, lookahead, wheelbase):
        return 1 / 0

    assert exercises.check_pure_pursuit(pure_pursuit) is False
    out = capsys.readouterr().out
    assert "raised ZeroDivisionError: division by zero" in out
    assert "call:     pure_pursuit(0.3, 10.0, 3.0)" in out and exercises.TRACEBACK_HINT in out


def test_a_stub_is_reported_as_not_implemented(capsys):
    def stub(*args):
        raise NotImplementedError

    for checker in exercises.ALL_CHECKERS.values():
        assert checker(stub) is False
    assert capsys.readouterr().out.count("not implemented") == len(exercises.ALL_CHECKERS)


def test_a_case_is_the_same_for_the_same_name_index_and_seed():
    for name, ex in exercises.EXERCISES.items():
        i = len(ex.fixed_cases) + 2  # a random case
        pairs = zip(exercises.case(name, i), exercises.case(name, i), strict=True)
        assert all(same_input(a, b) for a, b in pairs)
        pairs = zip(exercises.case(name, i), exercises.case(name, i, seed=1), strict=True)
        assert not all(same_input(a, b) for a, b in pairs)


def test_each_exercise_names_its_lesson():
    lessons = {name: ex.lesson for name, ex in exercises.EXERCISES.items()}
    assert lessons == {
        "curvature": "Lesson 1",
        "velocity_limit": "Lesson 2",
        "backward_pass": "Lesson 2",
        "pure_pursuit": "Lesson 1",
        "critic_target": "Lesson 3",
        "soft_update": "Lesson 3",
        "revo_a_action": "Lesson 4",
    }


def run_notebook_cells(replace_stubs: bool) -> str:
    """Execute exercises.py's code cells (optionally with the solutions in place of the stubs)
    and return what they printed; an exception fails the test."""
    namespace, out = {}, io.StringIO()
    with contextlib.redirect_stdout(out):
        for cell in jupytext.read(EXERCISES_DIR / "exercises.py").cells:
            if cell.cell_type == "code":
                exec(cell.source, namespace)
                if replace_stubs and cell.source.startswith("def "):
                    name = cell.source.split("(")[0].removeprefix("def ")
                    namespace[name] = getattr(S, name)
    return out.getvalue()


def test_the_unsolved_notebook_runs_to_the_end_with_a_verdict_per_exercise():
    out = run_notebook_cells(replace_stubs=False)
    assert out.count("[FAIL]") == out.count("not implemented yet") == len(exercises.EXERCISES)


def test_the_notebook_with_the_solutions_passes_every_check():
    assert run_notebook_cells(replace_stubs=True).count("[PASS]") == len(exercises.EXERCISES)


@pytest.mark.parametrize(
    "name, reference",
    [("curvature", "revo_lite.sim.paths:curvature"),
     ("velocity_limit", "revo_lite.vod:velocity_limit_curve"),
     ("soft_update", "revo_lite.ddpg:soft_update")],
)  # fmt: skip
def test_the_packages_own_function_is_not_an_answer(name, reference, capsys):
    module, attr = reference.split(":")
    fn = getattr(importlib.import_module(module), attr)
    assert exercises.ALL_CHECKERS[name](fn) is False
    assert "the package's own function" in capsys.readouterr().out


# --- The notebook's check is the grader's check ---------------------------------------------

ANSWERS = [(name, "solution", getattr(S, name)) for name in exercises.EXERCISES] + WRONG
ANSWER_IDS = [f"{name}-solution" for name in exercises.EXERCISES] + WRONG_IDS


def full_marks(name, fn) -> bool:
    """Does `fn` get exercise `name`'s points? Grading's verdict decides it."""
    try:
        grading.assert_passes(name, fn)
    except AssertionError:
        return False
    return True


@pytest.mark.parametrize("name, mistake, answer", ANSWERS, ids=ANSWER_IDS)
def test_the_notebooks_pass_is_the_exercises_full_marks(name, mistake, answer, capsys):
    """[PASS] in the notebook <=> full marks: the solutions pass and score, each wrong
    answer fails and scores nothing (a velocity limit capped at v_max on straights only
    showed [PASS] in the notebook and lost its 3 points when grading checked other cases)."""
    shown = exercises.ALL_CHECKERS[name](answer)
    assert capsys.readouterr().out.startswith("[PASS]" if shown else "[FAIL]")
    assert shown == full_marks(name, answer) == (mistake == "solution")


def test_a_function_fitted_to_the_hand_picked_cases_fails_on_the_random_ones(capsys):
    """Answers looked up from the hand-picked cases (the ones a failure prints first) pass
    those and fail the first random case, in the notebook and in the grade alike."""
    ex = exercises.EXERCISES["pure_pursuit"]
    answers = {args: ex.reference(*args) for args in ex.fixed_cases}

    def pure_pursuit(alpha, lookahead, wheelbase):
        return answers.get((alpha, lookahead, wheelbase), 0.0)

    assert exercises.check_pure_pursuit(pure_pursuit) is False
    assert f", case {len(ex.fixed_cases)}:" in capsys.readouterr().out
    assert not full_marks("pure_pursuit", pure_pursuit)
