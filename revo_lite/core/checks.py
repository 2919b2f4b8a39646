"""Input validation shared by the configuration dataclasses (one rule, one place).

Every numeric setting of the package is "a finite real number in a range" or
"a whole number in a range". `Range.check` accepts Python and numpy ints and
floats and rejects what would otherwise slip through or fail late:

* ``bool`` - ``True`` is an ``int`` in Python, but ``mass_kg=True`` is a bug;
* complex numbers, strings, ``None`` and other objects;
* NaN and +-inf (NaN compares False with everything, so ``not x > 0`` style
  checks let it through in one direction and not the other);
* for integer settings, floats (``episode_steps=1.5``).

The message names the field and the allowed range, e.g.
``VehicleParams.mass_kg must be a finite real number in (0, inf), got 'car'``.
Values are returned as plain ``float`` / ``int`` so that a frozen dataclass can
store them normalised (`check_fields`): ``np.float32(3200)`` becomes ``3200.0``.
"""

from __future__ import annotations

import math
import numbers
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Range:
    """An interval of allowed values; `integer` asks for a whole number (an int type)."""

    low: float = -math.inf
    high: float = math.inf
    low_open: bool = False
    high_open: bool = False
    integer: bool = False

    def __str__(self) -> str:
        left = "(" if self.low_open or self.low == -math.inf else "["
        right = ")" if self.high_open or self.high == math.inf else "]"

        def text(x) -> str:  # whole bounds in full (a seed's 2**64 - 1), others short
            return str(int(x)) if self.integer and math.isfinite(x) else f"{x:g}"

        return f"{left}{text(self.low)}, {text(self.high)}{right}"

    def check(self, where: str, value) -> float | int:
        """`value` as float (int if `integer`), or ValueError naming `where` and the range."""
        kind = "whole number" if self.integer else "finite real number"
        wanted = numbers.Integral if self.integer else numbers.Real
        if isinstance(value, bool | np.bool_) or not isinstance(value, wanted):
            raise ValueError(f"{where} must be a {kind} in {self}, got {value!r}")
        x = int(value) if self.integer else float(value)
        if not math.isfinite(x):
            raise ValueError(f"{where} must be a {kind} in {self}, got {value!r}")
        below = x <= self.low if self.low_open else x < self.low
        above = x >= self.high if self.high_open else x > self.high
        if below or above:
            raise ValueError(f"{where} must be a {kind} in {self}, got {value!r}")
        return x


POSITIVE = Range(0.0, math.inf, low_open=True)
NON_NEGATIVE = Range(0.0, math.inf)
UNIT_INTERVAL = Range(0.0, 1.0)
ANY_REAL = Range()
SEED_MAX = 2**64 - 1  # numpy.random.default_rng and torch.Generator.manual_seed accept 0..2**64-1


def check_fields(obj, ranges: dict[str, Range]) -> None:
    """Validate the named fields of (frozen) dataclass `obj` and store them normalised.

    ``object.__setattr__`` is the documented way for a frozen dataclass to set its
    own fields in ``__post_init__``.
    """
    owner = type(obj).__name__
    for name, allowed in ranges.items():
        object.__setattr__(obj, name, allowed.check(f"{owner}.{name}", getattr(obj, name)))


def check_instance(where: str, value, cls: type):
    """`value` if it is a `cls`, else ValueError naming `where` (early, not an AttributeError
    deep inside the simulator)."""
    if not isinstance(value, cls):
        raise ValueError(f"{where} must be a {cls.__name__}, got {value!r}")
    return value


def real_array(where: str, value) -> np.ndarray:
    """`value` as a float array, refusing what ``np.asarray(value, dtype=float)`` would quietly
    convert: complex numbers (it drops the imaginary part), strings ("0.5" parses), bools
    and objects. Integer and float arrays of any width are accepted."""
    arr = np.asarray(value)
    if arr.dtype.kind not in "iuf":
        raise ValueError(f"{where} must be real numbers (int or float), got dtype {arr.dtype}")
    return arr.astype(float)
