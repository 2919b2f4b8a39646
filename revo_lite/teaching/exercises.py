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

import copy
import dataclasses
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
import torch

from revo_lite import ddpg
from revo_lite.env.methods import revo_a_action
from revo_lite.sim.params import G, VehicleParams
from revo_lite.sim.paths import curvature as menger_curvature
from revo_lite.vod import velocity_limit_curve


class Mistake(NamedTuple):
    """A common mistake: recognised when the student's output equals `answer`'s on the
    failing input, or when the error the student's function raised contains `error`."""

    name: str
    hint: str
    answer: Callable | None = None
    error: str | None = None


@dataclasses.dataclass(frozen=True)
class Exercise:
    """One exercise: the reference answer, how its cases are made, its common mistakes."""

    name: str  # the key of EXERCISES and the stub's name in the notebook
    title: str
    lesson: str
    reference: Callable  # same signature as the student's function
    random_case: Callable[[np.random.Generator], tuple]
    fixed_cases: tuple[tuple, ...] = ()
    mistakes: tuple[Mistake, ...] = ()
    n_random: int = 20
    rtol: float = 1e-6
    atol: float = 1e-9
    literal_input: bool = True  # False: the input cannot be printed, `case()` regenerates it
    read_output: Callable[[Any, tuple], Any] | None = None  # (returned, args) -> the output
    element: str = "element"  # what one number of the output is, for the verdict

    def call(self, fn: Callable, args: tuple) -> Any:
        """fn's output on a private copy of `args` (a student may modify the inputs)."""
        args = copy.deepcopy(args)
        out = fn(*args)
        return self.read_output(out, args) if self.read_output else out


GENERIC_HINT = (
    "no common mistake gives this output: paste the call line into a cell and compare "
    "each step of your code with the formula, worked by hand on this input"
)
TRACEBACK_HINT = "paste the call line into a cell to see the whole traceback"


# --- Checking ----------------------------------------------------------------------------


def case(name: str, i: int, seed: int = 0) -> tuple:
    """The input of case `i` of exercise `name`: a hand-picked one, then random ones."""
    ex = EXERCISES[name]
    if i < len(ex.fixed_cases):
        return copy.deepcopy(ex.fixed_cases[i])
    return ex.random_case(np.random.default_rng([seed, i]))


def check_exercise(name: str, fn: Callable, seed: int = 0) -> bool:
    """Run `fn` on every case of exercise `name`; print [PASS] or the first failure."""
    ex = EXERCISES[name]
    if (getattr(fn, "__module__", None) or "").split(".")[0] == "revo_lite":
        print(
            f"[FAIL] {ex.title} ({ex.lesson}): {getattr(fn, '__qualname__', fn)} is the "
            "package's own function, not your answer: write the exercise yourself"
        )
        return False
    n_cases = len(ex.fixed_cases) + ex.n_random
    for i in range(n_cases):
        args = case(name, i, seed)
        expected = _to_array(ex.call(ex.reference, args))
        try:
            out = ex.call(fn, args)
        except NotImplementedError:
            print(f"[FAIL] {ex.title} ({ex.lesson}): not implemented yet (the stub raises it)")
            return False
        except Exception as exc:  # a student's bug: report it, don't crash the notebook
            hints = [m.hint for m in ex.mistakes if m.error and m.error in str(exc)]
            problem = f"raised {type(exc).__name__}: {exc}"
            return _fail(ex, fn, i, seed, args, problem, hints or [TRACEBACK_HINT])
        got = _to_array(out)
        if got is None:
            if out is None:
                return _fail(ex, fn, i, seed, args, "returned None", ["end with `return ...`"])
            problem = f"returned a {type(out).__name__}, not numbers"
            return _fail(ex, fn, i, seed, args, problem, ["return a number or an array"])
        if not _agrees(got, expected, ex):
            hints = [m.hint for m in ex.mistakes if m.answer and _matches(ex, m, args, got)]
            problem = _difference(expected, got, ex)
            return _fail(ex, fn, i, seed, args, problem, hints or [GENERIC_HINT], expected, got)
    print(f"[PASS] {ex.title} ({ex.lesson}): all {n_cases} cases agree with the reference")
    return True


def _to_array(out: Any) -> np.ndarray | None:
    if isinstance(out, torch.Tensor):
        out = out.detach().cpu().numpy()
    try:
        return None if out is None else np.asarray(out, dtype=float)
    except (TypeError, ValueError):
        return None


def _agrees(got: np.ndarray | None, expected: np.ndarray, ex: Exercise) -> bool:
    return (
        got is not None
        and got.shape == expected.shape
        and bool(np.allclose(got, expected, rtol=ex.rtol, atol=ex.atol, equal_nan=True))
    )


def _matches(ex: Exercise, mistake: Mistake, args: tuple, got: np.ndarray) -> bool:
    """Does the student's output equal the mistake's on this input?"""
    try:
        with np.errstate(all="ignore"):
            return _agrees(_to_array(ex.call(mistake.answer, args)), got, ex)
    except Exception:  # a mistake that cannot run on this input is not the one made
        return False


def _difference(expected: np.ndarray, got: np.ndarray, ex: Exercise) -> str:
    if got.shape != expected.shape:
        return f"wrong shape: expected {expected.shape}, got {got.shape}"
    close = np.isclose(got, expected, rtol=ex.rtol, atol=ex.atol, equal_nan=True).ravel()
    bad = int(np.argmin(close))
    where = f"{ex.element} {bad}: " if expected.size > 1 else ""
    return f"{where}expected {expected.ravel()[bad]:.6g}, got {got.ravel()[bad]:.6g}"


def _fail(ex, fn, i, seed, args, problem, hints, expected=None, got=None) -> bool:
    lines = [f"[FAIL] {ex.title} ({ex.lesson}), case {i}: {problem}"]
    lines.append(f"  call:     {call_line(ex, fn, i, seed, args)}")
    if expected is not None:
        lines += [_show("  expected: ", expected), _show("  got:      ", got)]
    lines += [f"  hint:     {hint}" for hint in dict.fromkeys(hints)]
    print("\n".join(lines))
    return False


def call_line(ex: Exercise, fn: Callable, i: int, seed: int, args: tuple) -> str:
    """The failing call as Python: the full input, or the `case()` that regenerates it."""
    name = getattr(fn, "__name__", "")
    name = name if name.isidentifier() else ex.name
    if ex.literal_input:
        return f"{name}({', '.join(_literal(a) for a in args)})"
    seed_arg = f", seed={seed}" if seed else ""
    return f'{name}(*check.case("{ex.name}", {i}{seed_arg}))'


def _literal(x: Any) -> str:
    """`x` as Python source that rebuilds it exactly (repr of float is exact)."""
    if isinstance(x, torch.Tensor):  # float32: the 6-decimal value rebuilds the same float32
        return f"torch.tensor({[round(v, 6) for v in x.tolist()]!r})"
    if isinstance(x, np.ndarray):
        return f"np.array({x.tolist()!r})"
    if isinstance(x, VehicleParams):
        default = VehicleParams()
        changed = [
            f"{f.name}={getattr(x, f.name)!r}"
            for f in dataclasses.fields(x)
            if getattr(x, f.name) != getattr(default, f.name)
        ]
        return f"VehicleParams({', '.join(changed)})"
    return repr(x)


def _show(label: str, a: np.ndarray) -> str:
    if a.size == 1:
        return f"{label}{a.item():.6g}"
    return label + np.array2string(a, precision=6, separator=", ", prefix=label)


def _rounded(rng: np.random.Generator, low: float, high: float, size=None, decimals=2):
    """Uniform random numbers rounded to `decimals`, so that they print short and exact."""
    return np.round(rng.uniform(low, high, size), decimals)


# --- 1. Curvature (Lesson 1) -------------------------------------------------------------


def curvature_reference(points: np.ndarray) -> np.ndarray:
    """kappa_i = 2 (a x b) / (|a| |b| |c|) with a = p_i - p_{i-1}, b = p_{i+1} - p_i,
    c = p_{i+1} - p_{i-1} (Menger: 4 area / product of the sides, > 0 turning left);
    the two end points copy their neighbour."""
    return menger_curvature(np.asarray(points, dtype=float))


def _random_polyline(rng: np.random.Generator) -> tuple:
    n = int(rng.integers(3, 8))
    heading = np.cumsum(rng.uniform(-0.6, 0.6, n - 1))
    steps = rng.uniform(0.5, 2.0, n - 1)[:, None] * np.c_[np.cos(heading), np.sin(heading)]
    return (np.round(np.vstack([[0.0, 0.0], np.cumsum(steps, axis=0)]), 2),)


def _curvature_with_zero_ends(points):
    kappa = curvature_reference(points)
    kappa[[0, -1]] = 0.0
    return kappa


_FACTOR_2 = (
    "off by a factor 2: kappa = 4 area / (|a| |b| |c|) and the triangle's area is (a x b) / 2, "
    "so kappa = 2 (a x b) / (|a| |b| |c|)"
)
CURVATURE = Exercise(
    name="curvature",
    title="1. curvature",
    lesson="Lesson 1",
    reference=curvature_reference,
    random_case=_random_polyline,
    # An S: a left turn, then right turns, so that a lost or flipped sign shows.
    fixed_cases=((np.array([[0.0, 0.0], [1.0, 0.0], [2.0, 0.5], [3.0, 0.5], [4.0, 0.0]]),),),
    mistakes=(
        Mistake(
            "unsigned",
            "the sign is lost: kappa is signed (> 0 turning left, < 0 turning right); keep the "
            "sign of the cross product a x b, no abs() or norm of it",
            lambda p: np.abs(curvature_reference(p)),
        ),
        Mistake(
            "sign_flipped",
            "the sign is flipped: a x b = a_x b_y - a_y b_x with a = p_i - p_{i-1} first, "
            "so that a left turn is positive",
            lambda p: -curvature_reference(p),
        ),
        Mistake("factor_2", _FACTOR_2, lambda p: curvature_reference(p) / 2),
        Mistake("factor_2", _FACTOR_2, lambda p: curvature_reference(p) * 2),
        Mistake(
            "ends",
            "the end points: kappa_0 copies kappa_1 and kappa_{N-1} copies kappa_{N-2}",
            _curvature_with_zero_ends,
        ),
    ),
)


# --- 2. Velocity limit curve (Lesson 2) --------------------------------------------------


def velocity_limit_reference(kappa: np.ndarray, params: VehicleParams) -> np.ndarray:
    """v_lim = min(sqrt(mu g / |kappa|), sqrt(g t / (2 h |kappa|)),
    sqrt(alpha_max / (G_phi |kappa|)), v_max); each square root is infinite at kappa = 0."""
    return velocity_limit_curve(np.asarray(kappa, dtype=float), params)


def _random_curvatures(rng: np.random.Generator) -> tuple:
    kappa = _rounded(rng, -0.2, 0.2, int(rng.integers(2, 8)), decimals=3)
    kappa[rng.random(kappa.shape) < 0.2] = 0.0
    mu, alpha = float(rng.choice([0.3, 0.8, 5.0])), float(rng.choice([4.0, 30.0]))
    return kappa, VehicleParams(mu=mu, alpha_max_deg=alpha)


def _lateral_limit(p: VehicleParams, alpha_max: float) -> float:
    """The smallest lateral acceleration limit [m/s^2]: sliding, rollover, roll limit."""
    return min(p.mu * G, p.tipover_accel_mps2, alpha_max / p.roll_gradient_rad_per_mps2)


VELOCITY_LIMIT = Exercise(
    name="velocity_limit",
    title="2. velocity limit",
    lesson="Lesson 2",
    reference=velocity_limit_reference,
    random_case=_random_curvatures,
    # First a roll limit of 0.1 deg, where leaving the roll limit out (the rollover limit
    # 11.45 m/s^2 binds) and taking it in degrees (0.1 / G_phi = 9.33 m/s^2) give different
    # speeds; then the default parameters, where the roll limit binds: a straight, a left
    # and a right turn.
    fixed_cases=(
        (np.array([0.05, -0.02]), VehicleParams(alpha_max_deg=0.1)),
        (np.array([0.0, 0.05, -0.1, 0.2]), VehicleParams()),
    ),
    mistakes=(
        Mistake(
            "no_roll_limit",
            "the roll limit alpha_max / G_phi (params.alpha_max_rad / "
            "params.roll_gradient_rad_per_mps2) caps the lateral acceleration too, besides "
            "sliding and rollover",
            lambda k, p: np.minimum(
                np.sqrt(min(p.mu * G, p.tipover_accel_mps2) / np.abs(k)), p.v_max_mps
            ),
        ),
        Mistake(
            "no_v_max",
            "cap at v_max (params.v_max_mps): on a straight (kappa = 0) every "
            "sqrt(a / |kappa|) is infinite",
            lambda k, p: np.sqrt(_lateral_limit(p, p.alpha_max_rad) / np.abs(k)),
        ),
        Mistake(
            "signed",
            "use |kappa|: a right turn (kappa < 0) limits the speed as much as a left one "
            "(sqrt of a negative number is nan)",
            lambda k, p: np.minimum(np.sqrt(_lateral_limit(p, p.alpha_max_rad) / k), p.v_max_mps),
        ),
        Mistake(
            "degrees",
            "alpha_max in radians (params.alpha_max_rad), not degrees: G_phi is in rad/(m/s^2)",
            lambda k, p: np.minimum(
                np.sqrt(_lateral_limit(p, p.alpha_max_deg) / np.abs(k)), p.v_max_mps
            ),
        ),
        Mistake(
            "only_sliding",
            "take the smallest of the three lateral limits: sliding mu g, rollover "
            "g t / (2 h) (params.tipover_accel_mps2) and the roll limit alpha_max / G_phi",
            lambda k, p: np.minimum(np.sqrt(p.mu * G / np.abs(k)), p.v_max_mps),
        ),
    ),
)


# --- 3. VOD's backward pass (Lesson 2) ---------------------------------------------------


def backward_pass_reference(v_limit: np.ndarray, ds: np.ndarray, a_brake: float) -> np.ndarray:
    """v_{N-1} = v_lim[N-1];  v_i = min(v_lim[i], sqrt(v_{i+1}^2 + 2 a_brake ds_i)) for
    i = N-2 .. 0: braking at a_brake over ds changes b = v^2 by 2 a_brake ds."""
    return _braking_pass(v_limit, ds, a_brake)


def _braking_pass(v_limit, ds, a_brake, factor=2.0, ahead_from_limit=False):
    v = np.array(v_limit, dtype=float)
    ahead = np.array(v_limit, dtype=float) if ahead_from_limit else v
    for i in range(len(v) - 2, -1, -1):
        v[i] = min(v[i], np.sqrt(ahead[i + 1] ** 2 + factor * a_brake * ds[i]))
    return v


def _forward_pass(v_limit, ds, a_brake):
    v = np.array(v_limit, dtype=float)
    for i in range(1, len(v)):
        v[i] = min(v[i], np.sqrt(v[i - 1] ** 2 + 2 * a_brake * ds[i - 1]))
    return v


def _random_limit_curve(rng: np.random.Generator) -> tuple:
    n = int(rng.integers(2, 10))
    v_limit = _rounded(rng, 0.0, 30.0, n, decimals=1)
    if rng.random() < 0.5:  # stop at the end, as VOD does; else end at the limit there
        v_limit[-1] = 0.0
    return v_limit, _rounded(rng, 0.2, 2.0, n - 1, decimals=1), float(_rounded(rng, 1.0, 8.0))


BACKWARD_PASS = Exercise(
    name="backward_pass",
    title="3. backward pass",
    lesson="Lesson 2",
    reference=backward_pass_reference,
    random_case=_random_limit_curve,
    # Stop at the end: the braking curve 0, 2, 2.83, 3.46, 4 m/s runs under the limit 10.
    # Then an end speed of 3 m/s (the last point keeps its limit): 3, 3.61, 4.12, 4.58, 5.
    fixed_cases=(
        (np.array([10.0, 10.0, 10.0, 10.0, 0.0]), np.array([1.0, 1.0, 1.0, 1.0]), 2.0),
        (np.array([10.0, 10.0, 10.0, 10.0, 3.0]), np.array([1.0, 1.0, 1.0, 1.0]), 2.0),
    ),
    mistakes=(
        Mistake(
            "end_zero",
            "the last point keeps its own limit v_limit[-1] (the end speed): it is 0 only "
            "where the plan must stop there",
            lambda v, ds, a: _braking_pass(np.append(v[:-1], 0.0), ds, a),
        ),
        Mistake(
            "factor_2",
            "the factor 2: v_i^2 = v_{i+1}^2 + 2 a_brake ds_i (from v^2 = v0^2 - 2 a s)",
            lambda v, ds, a: _braking_pass(v, ds, a, factor=1.0),
        ),
        Mistake(
            "forward",
            "run the pass backwards, from the last point to the first: each point must still "
            "be able to brake down to every speed after it, down to the end speed",
            _forward_pass,
        ),
        Mistake(
            "limit_ahead",
            "use the v_{i+1} you have just computed, not v_limit[i+1]: braking for a slow "
            "point may have to start many points before it",
            lambda v, ds, a: _braking_pass(v, ds, a, ahead_from_limit=True),
        ),
    ),
)


# --- 4. Pure pursuit (Lesson 1) ----------------------------------------------------------


def pure_pursuit_reference(alpha: float, lookahead_m: float, wheelbase_m: float) -> float:
    """delta = atan(2 L sin(alpha) / L_d): the rear axle follows the arc through the target,
    of curvature 2 sin(alpha) / L_d, and a bicycle steers it with tan(delta) = L kappa
    (Snider 2009, eq. 6)."""
    return float(np.arctan(2.0 * wheelbase_m * np.sin(alpha) / lookahead_m))


PURE_PURSUIT = Exercise(
    name="pure_pursuit",
    title="4. pure pursuit",
    lesson="Lesson 1",
    reference=pure_pursuit_reference,
    random_case=lambda rng: (
        float(_rounded(rng, -1.2, 1.2, decimals=3)),
        float(_rounded(rng, 1.0, 20.0, decimals=1)),
        float(_rounded(rng, 2.0, 4.0)),
    ),
    fixed_cases=((0.3, 10.0, 3.0),),
    n_random=30,
    mistakes=(
        Mistake(
            "factor_2",
            "the factor 2: the arc through the target has radius R = L_d / (2 sin(alpha))",
            lambda al, ld, L: np.arctan(L * np.sin(al) / ld),
        ),
        Mistake(
            "arcsin",
            "arctan, not arcsin: a bicycle turning on radius R steers tan(delta) = L / R",
            lambda al, ld, L: np.arcsin(2 * L * np.sin(al) / ld),
        ),
        Mistake(
            "degrees",
            "return radians, not degrees (np.arctan already gives radians)",
            lambda al, ld, L: np.degrees(pure_pursuit_reference(al, ld, L)),
        ),
    ),
)


# --- 5. DDPG critic target (Lesson 3) ----------------------------------------------------


def critic_target_reference(reward, terminated, truncated, next_q, gamma):
    """y = r + gamma (1 - terminated) Q'(s', mu'(s')).

    Only a *terminated* transition (the episode ended by itself: s' has no future) stops
    the bootstrap. A *truncated* one (the time limit) keeps it: the task would go on from
    s'. So `truncated` is not used - on purpose (`revo_lite.ddpg.critic_target`)."""
    return ddpg.critic_target(reward, terminated, next_q, gamma)


def _random_batch(rng: np.random.Generator) -> tuple:
    b = int(rng.integers(1, 8))
    reward, next_q = np.round(rng.normal(size=(2, b)), 2)
    terminated, truncated = (rng.random((2, b)) < 0.3).astype(float)
    gamma = float(_rounded(rng, 0.9, 0.999, decimals=3))
    f32 = [torch.tensor(x, dtype=torch.float32) for x in (reward, terminated, truncated, next_q)]
    return (*f32, gamma)


CRITIC_TARGET = Exercise(
    name="critic_target",
    title="5. critic target",
    lesson="Lesson 3",
    reference=critic_target_reference,
    random_case=_random_batch,
    # Rows: running, terminated, truncated only (bootstraps!), terminated and truncated.
    fixed_cases=(
        (
            torch.tensor([0.5, -1.0, 0.25, 2.0]),
            torch.tensor([0.0, 1.0, 0.0, 1.0]),
            torch.tensor([0.0, 0.0, 1.0, 1.0]),
            torch.tensor([2.0, 3.0, -1.5, 1.0]),
            0.9,
        ),
    ),
    rtol=1e-5,
    atol=1e-6,
    mistakes=(
        Mistake(
            "truncated_as_terminal",
            "truncation is not termination: a time-limit cut (truncated) must keep the "
            "bootstrap gamma Q'; only terminated stops it, y = r + gamma (1 - terminated) Q'",
            lambda r, d, t, q, g: ddpg.critic_target(r, torch.maximum(d, t), q, g),
        ),
        Mistake(
            "no_mask",
            "a terminated transition has no future: multiply the bootstrap by (1 - terminated)",
            lambda r, d, t, q, g: r + g * q,
        ),
        Mistake(
            "mask_flipped",
            "the mask is flipped: bootstrap when the episode did NOT terminate, (1 - terminated)",
            lambda r, d, t, q, g: r + g * d * q,
        ),
        Mistake(
            "sum_of_flags",
            "1 - (terminated + truncated) is -1 where both flags are set, and a truncated "
            "transition keeps its bootstrap anyway: y = r + gamma (1 - terminated) Q'",
            lambda r, d, t, q, g: r + g * (1 - (d + t)) * q,
        ),
        Mistake(
            "flags_swapped",
            "the flags are swapped: the mask is (1 - terminated), the second argument, not "
            "(1 - truncated)",
            lambda r, d, t, q, g: r + g * (1 - t) * q,
        ),
        Mistake(
            "column",
            "return shape (B,), not (B, 1): a critic's [B, 1] output against a [B] target "
            "broadcasts to [B, B] in the loss, silently; use .squeeze(-1)",
            lambda r, d, t, q, g: critic_target_reference(r, d, t, q, g)[:, None],
        ),
        Mistake(
            "python_logic",
            "on tensors use arithmetic, (1 - terminated), not Python's `not`, `and`, `or`, `if`",
            error="Boolean value of Tensor",
        ),
    ),
)


# --- 6. Soft target update (Lesson 3) ----------------------------------------------------


def soft_update_reference(target_net, net, tau):
    """theta' <- tau theta + (1 - tau) theta' for every pair of parameters, in place."""
    ddpg.soft_update(target_net, net, tau)


def _small_network(rng: np.random.Generator) -> torch.nn.Module:
    net = torch.nn.Sequential(torch.nn.Linear(2, 3), torch.nn.ReLU(), torch.nn.Linear(3, 1))
    with torch.no_grad():
        for p in net.parameters():
            p.copy_(torch.as_tensor(np.round(rng.normal(size=tuple(p.shape)), 2)))
    return net


def _parameters(out, args) -> torch.Tensor:
    """The target network's parameters after the update: of the network that was passed in.
    A returned new network does not count - DDPG holds the target it made, so the update
    must change that one in place."""
    return torch.cat([p.detach().flatten() for p in args[0].parameters()])


SOFT_UPDATE = Exercise(
    name="soft_update",
    title="6. soft update",
    lesson="Lesson 3",
    reference=soft_update_reference,
    random_case=lambda rng: (
        _small_network(rng),
        _small_network(rng),
        float(rng.choice([0.005, 0.01, 0.05, 0.1, 0.2])),
    ),
    n_random=10,
    rtol=1e-5,
    atol=1e-7,
    literal_input=False,
    read_output=_parameters,
    element="target parameter (flattened)",
    mistakes=(
        Mistake(
            "swapped",
            "tau and 1 - tau are swapped: the target moves a small step tau towards the "
            "online network, theta' <- tau theta + (1 - tau) theta'",
            lambda t, n, tau: ddpg.soft_update(t, n, 1.0 - tau),
        ),
        Mistake(
            "hard_copy",
            "that is a hard copy (theta' <- theta): blend, theta' <- tau theta + (1 - tau) theta'",
            lambda t, n, tau: ddpg.soft_update(t, n, 1.0),
        ),
        Mistake(
            "unchanged",
            "the target did not change: update its parameters in place, "
            "p_targ.mul_(1 - tau).add_(tau * p); `p_targ = new` only rebinds a name, and a "
            "returned new network is not the target DDPG holds",
            lambda t, n, tau: None,
        ),
        Mistake(
            "no_grad",
            "in-place updates of parameters go inside `with torch.no_grad():`",
            error="leaf Variable",
        ),
    ),
)


# --- 7. REVO+A action (Lesson 4) ---------------------------------------------------------


def revo_a_action_reference(tau_vod: float, a_agent: float, k: float) -> float:
    """tau = clip(tau_VOD + k a, -1, 1): VOD's action plus k times the agent's correction,
    with the authority k (`EnvConfig.revo_a_authority`; k = 1 is the paper's literal sum)."""
    return float(revo_a_action(np.array([tau_vod]), [a_agent], k)[0])


REVO_A_ACTION = Exercise(
    name="revo_a_action",
    title="7. REVO+A action",
    lesson="Lesson 4",
    reference=revo_a_action_reference,
    random_case=lambda rng: (
        float(_rounded(rng, -1.0, 1.0)),
        float(_rounded(rng, -1.0, 1.0)),
        float(rng.choice([1.0, 2.0])),
    ),
    # Each shows one mistake alone: k matters; the sum saturates; k a alone exceeds 1.
    fixed_cases=((0.2, 0.3, 2.0), (-0.2, 0.8, 2.0), (0.9, 0.5, 1.0), (-0.8, -0.7, 1.0)),
    n_random=30,
    mistakes=(
        Mistake(
            "no_clip",
            "keep the executed action inside [-1, 1]: clip(tau_VOD + k a, -1, 1)",
            lambda t, a, k: t + k * a,
        ),
        Mistake(
            "no_authority",
            "scale the agent's correction by the authority k: tau_VOD + k a",
            lambda t, a, k: float(np.clip(t + a, -1.0, 1.0)),
        ),
        Mistake(
            "clipped_correction",
            "clip the sum tau_VOD + k a, not the correction k a alone",
            lambda t, a, k: t + float(np.clip(k * a, -1.0, 1.0)),
        ),
    ),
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
