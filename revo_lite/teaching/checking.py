"""The checking engine behind the exercises (`revo_lite.teaching.exercises` holds the seven
exercises themselves).

An `Exercise` says what the student's function must compute: the reference answer, how its
inputs are made (a few hand-picked cases, then random ones), what else the function must
respect (the type it returns, the arguments it must leave as they were) and the common
mistakes, each with its hint. `verdict(ex, fn)` runs the student's `fn` on every case and
returns one verdict, `[PASS]` or the first `[FAIL]`; it never raises.

`verdict` is the only check: the notebook prints it and grading (`revo_lite.teaching.grading`)
gives an exercise its points exactly when it passes, so a `[PASS]` in the notebook is the
exercise's full marks. The cases are no secret (`case()` rebuilds any of them); there are many
of them, 40 random ones by default, so that a near miss (a cap forgotten on gentle curves, a
vehicle parameter taken from the default car) meets a case that shows it.

A function passes a case when, on a private copy of the case's input:

- its output agrees with the reference's (same shape, within `rtol`/`atol`), and is of the
  type the exercise asks for (`Exercise.returns`: a tensor for the critic target);
- it left every argument as it was, except those it is meant to change (`Exercise.changes`:
  the soft update's target network). A backward pass that overwrites the caller's `v_limit`,
  or a soft update that moves the online network, fails even when its output is right.

A `[FAIL]` verdict is reproducible and, where it can be, explained:

- ``call:`` is the failing call, ready to paste into a cell: the input in full, or, when it
  cannot be printed (two networks), the ``check.case(name, i, seed)`` that regenerates it.
- ``hint:`` names a common mistake when the output equals what that mistake gives on this
  input, when the error raised is the one that mistake causes, when the argument changed or
  the type returned is the one that mistake gives; otherwise a generic hint.

The package's own answer is no answer: a function of revo_lite itself fails, and so does a
function that calls one of the exercise's `package_answers` (or its reference) while it runs,
e.g. ``def curvature(p): return revo_lite.sim.paths.curvature(p)``. A profile hook
(`sys.setprofile`) watches the calls the student's function makes, for their code objects.
"""

from __future__ import annotations

import copy
import dataclasses
import inspect
import sys
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
import torch

from revo_lite.sim.params import VehicleParams


class Mistake(NamedTuple):
    """A common mistake, recognised by one of: the student's output equals `answer`'s on the
    failing input; the error the student's function raised contains `error`; the function
    changed its argument named `changed`; it returned an instance of `returned` where the
    exercise asks for another type."""

    name: str
    hint: str
    answer: Callable | None = None
    error: str | None = None
    changed: str | None = None
    returned: type | None = None


@dataclasses.dataclass(frozen=True)
class Exercise:
    """One exercise: the reference answer, how its cases are made, what else the function
    must respect (`returns`, `changes`), its common mistakes."""

    name: str  # the key of EXERCISES and the stub's name in the notebook
    title: str
    lesson: str
    reference: Callable  # same signature as the student's function
    random_case: Callable[[np.random.Generator], tuple]
    fixed_cases: tuple[tuple, ...] = ()
    mistakes: tuple[Mistake, ...] = ()
    n_random: int = 40
    rtol: float = 1e-6
    atol: float = 1e-9
    literal_input: bool = True  # False: the input cannot be printed, `case()` regenerates it
    read_output: Callable[[Any, tuple], Any] | None = None  # (returned, args) -> the output
    element: str = "element"  # what one number of the output is, for the verdict
    package_answers: tuple[Callable, ...] = ()  # revo_lite's functions that do the exercise
    returns: type | None = None  # the type the output must have (None: any numbers)
    changes: tuple[str, ...] = ()  # the arguments fn is meant to change; the others must not

    def run(self, fn: Callable, args: tuple) -> tuple[Any, tuple]:
        """fn's output on a private copy of `args`, and that copy after the call (a student
        may modify the inputs; `verdict` compares the copy with `args`)."""
        args = copy.deepcopy(args)
        out = fn(*args)
        return (self.read_output(out, args) if self.read_output else out), args

    def call(self, fn: Callable, args: tuple) -> Any:
        """fn's output on a private copy of `args`."""
        return self.run(fn, args)[0]

    @property
    def arg_names(self) -> list[str]:
        """The names of the arguments, as the reference answer calls them."""
        return list(inspect.signature(self.reference).parameters)

    @property
    def n_cases(self) -> int:
        return len(self.fixed_cases) + self.n_random


class Verdict(NamedTuple):
    """What the checker prints (`text`, one verdict) and whether every case passed."""

    passed: bool
    text: str


GENERIC_HINT = (
    "no common mistake gives this output: paste the call line into a cell and compare "
    "each step of your code with the formula, worked by hand on this input"
)
TRACEBACK_HINT = "paste the call line into a cell to see the whole traceback"
OWN_ANSWER = "write the exercise yourself"


def case(ex: Exercise, i: int, seed: int = 0) -> tuple:
    """The input of case `i` of `ex`: a hand-picked one, then random ones from
    ``np.random.default_rng([seed, i])``."""
    if i < len(ex.fixed_cases):
        return copy.deepcopy(ex.fixed_cases[i])
    return ex.random_case(np.random.default_rng([seed, i]))


def rounded(rng: np.random.Generator, low: float, high: float, size=None, decimals=2):
    """Uniform random numbers rounded to `decimals`, so that they print short and exact."""
    return np.round(rng.uniform(low, high, size), decimals)


def verdict(ex: Exercise, fn: Callable, seed: int = 0, run: Callable | None = None) -> Verdict:
    """Run `fn` on every case of `ex`: [PASS], or the first failure with its call and hint.
    The one check there is: the notebook prints it, grading marks it (seed 0 in both).

    `run(ex, fn, args) -> (output, the copy of args after the call, the package function fn
    called or None)` makes each call: `watched_run` by default, here; grading passes one
    that calls `fn` in the submission's own process (`revo_lite.teaching.grading`), so that
    this function, which decides, never runs a submission's code."""
    head = f"{ex.title} ({ex.lesson})"
    if (getattr(fn, "__module__", None) or "").split(".")[0] == "revo_lite":
        own = f"{getattr(fn, '__qualname__', fn)} is the package's own function"
        return Verdict(False, f"[FAIL] {head}: {own}, not your answer: {OWN_ANSWER}")
    run = run or watched_run
    for i in range(ex.n_cases):
        args = case(ex, i, seed)
        expected = _to_array(ex.call(ex.reference, args))
        try:
            out, after, called = run(ex, fn, args)
        except NotImplementedError:
            return Verdict(False, f"[FAIL] {head}: not implemented yet (the stub raises it)")
        except Exception as exc:  # a student's bug: report it, don't crash the notebook
            hints = [m.hint for m in ex.mistakes if m.error and m.error in str(exc)]
            problem = f"raised {type(exc).__name__}: {exc}"
            return _fail(ex, fn, i, seed, args, problem, hints or [TRACEBACK_HINT])
        if called is not None:
            own = f"{_name(fn, ex)} calls the package's own function {called}"
            return Verdict(False, f"[FAIL] {head}: {own}, not your answer: {OWN_ANSWER}")
        got = _to_array(out)
        if got is None:
            if out is None:
                return _fail(ex, fn, i, seed, args, "returned None", ["end with `return ...`"])
            problem = f"returned a {type(out).__name__}, not numbers"
            return _fail(ex, fn, i, seed, args, problem, ["return a number or an array"])
        if ex.returns is not None and not isinstance(out, ex.returns):
            asked = _type_name(ex.returns)
            problem = f"returned a {_type_name(type(out))} where a {asked} is asked"
            hints = [m.hint for m in ex.mistakes if m.returned and isinstance(out, m.returned)]
            return _fail(ex, fn, i, seed, args, problem, hints or [f"return a {asked}"])
        if not _agrees(got, expected, ex):
            hints = [m.hint for m in ex.mistakes if m.answer and _matches(ex, m, args, got)]
            problem = _difference(expected, got, ex)
            return _fail(ex, fn, i, seed, args, problem, hints or [GENERIC_HINT], expected, got)
        changed = _changed_argument(ex, args, after)
        if changed is not None:
            problem = f"changed its argument `{changed}`: the caller's {changed} is not as it was"
            hints = [m.hint for m in ex.mistakes if m.changed == changed]
            default = f"leave `{changed}` as it was: compute on a copy of it"
            return _fail(ex, fn, i, seed, args, problem, hints or [default])
    return Verdict(True, f"[PASS] {head}: all {ex.n_cases} cases agree with the reference")


def _changed_argument(ex: Exercise, before: tuple, after: tuple) -> str | None:
    """The name of the first argument that the call changed and was not meant to change."""
    for name, a, b in zip(ex.arg_names, before, after, strict=True):
        if name not in ex.changes and not _same_value(a, b):
            return name
    return None


def _same_value(a: Any, b: Any) -> bool:
    """Equal in type, shape and every number (NaN equals NaN); networks by their state."""
    if isinstance(a, torch.nn.Module):
        sa, sb = a.state_dict(), b.state_dict()
        return sa.keys() == sb.keys() and all(_same_value(sa[k], sb[k]) for k in sa)
    if isinstance(a, torch.Tensor):
        return (
            isinstance(b, torch.Tensor)
            and a.dtype == b.dtype
            and a.shape == b.shape
            and bool(torch.equal(a.isnan(), b.isnan()))
            and bool(torch.equal(a.nan_to_num(), b.nan_to_num()))
        )
    if isinstance(a, np.ndarray):
        return (
            isinstance(b, np.ndarray)
            and a.dtype == b.dtype
            and a.shape == b.shape
            and bool(np.array_equal(a, b, equal_nan=a.dtype.kind in "fc"))
        )
    if isinstance(a, float) and isinstance(b, float) and a != a:
        return b != b  # NaN
    return type(a) is type(b) and a == b


def _type_name(t: type) -> str:
    module = t.__module__
    return t.__qualname__ if module == "builtins" else f"{module.split('.')[0]}.{t.__qualname__}"


# --- Watching for the package's own answer -------------------------------------------------


def watched_run(ex: Exercise, fn: Callable, args: tuple) -> tuple[Any, tuple, str | None]:
    """`Exercise.run` (fn's output on a private copy of `args`, and that copy after the
    call) and the first of the exercise's reference and package answers that fn called
    while it ran (None: none)."""
    with package_watch(ex) as watch:
        out, after = ex.run(fn, args)
    return out, after, watch.called


def package_watch(ex: Exercise) -> _CallWatch:
    """A context in which `called` becomes the name of the first of ex's reference and
    package answers called."""
    return _CallWatch(_code_objects((ex.reference, *ex.package_answers)))


def _code_objects(functions) -> dict:
    """{code object: 'module.qualname'} of the functions (unwrapped, methods too)."""
    codes = {}
    for f in functions:
        f = inspect.unwrap(f)
        code = getattr(f, "__code__", None)
        if code is not None:
            codes[code] = f"{f.__module__}.{f.__qualname__}"
    return codes


class _CallWatch:
    """A context in which `called` becomes the name of the first watched function called
    (in this thread), through the profile hook; the hook in place before is restored."""

    def __init__(self, codes: dict):
        self.codes, self.called, self._before = codes, None, None

    def _hook(self, frame, event, arg):
        if event == "call" and self.called is None and frame.f_code in self.codes:
            self.called = self.codes[frame.f_code]

    def __enter__(self):
        self._before = sys.getprofile()
        sys.setprofile(self._hook)
        return self

    def __exit__(self, *exc):
        sys.setprofile(self._before)
        return False


# --- Comparing and printing ----------------------------------------------------------------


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


def _fail(ex, fn, i, seed, args, problem, hints, expected=None, got=None) -> Verdict:
    lines = [f"[FAIL] {ex.title} ({ex.lesson}), case {i}: {problem}"]
    lines.append(f"  call:     {call_line(ex, fn, i, seed, args)}")
    if expected is not None:
        lines += [_show("  expected: ", expected), _show("  got:      ", got)]
    lines += [f"  hint:     {hint}" for hint in dict.fromkeys(hints)]
    return Verdict(False, "\n".join(lines))


def _name(fn: Callable, ex: Exercise) -> str:
    name = getattr(fn, "__name__", "")
    return name if name.isidentifier() else ex.name


def call_line(ex: Exercise, fn: Callable, i: int, seed: int, args: tuple) -> str:
    """The failing call as Python: the full input, or the `case()` that regenerates it."""
    if ex.literal_input:
        return f"{_name(fn, ex)}({', '.join(_literal(a) for a in args)})"
    seed_arg = f", seed={seed}" if seed else ""
    return f'{_name(fn, ex)}(*check.case("{ex.name}", {i}{seed_arg}))'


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
