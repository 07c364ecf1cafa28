"""Allowed parameter values, stated once as data (as scikit-learn does).

Each constraint checks one value and, when it fails, says what is allowed in
words that go straight into the one-line error a user sees.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from numbers import Integral, Real


class ConfigError(ValueError):
    """An invalid configuration value; the message names the field and what is allowed."""


@dataclass(frozen=True)
class Interval:
    """A number in an interval. ``kind`` is ``int`` or ``float``.

    ``why`` says why the interval ends where it does (for a bound that is a
    sanity limit rather than a rule of the model); it goes into the message.
    """

    kind: type
    low: float | None = None
    high: float | None = None
    low_open: bool = False
    high_open: bool = False
    why: str = ""

    def coerce(self, value):
        if isinstance(value, bool):
            raise TypeError
        if self.kind is int:
            if isinstance(value, Integral):
                return int(value)
            if isinstance(value, Real) and float(value).is_integer():
                return int(value)
            if isinstance(value, str):
                return int(value.strip())
            raise TypeError
        if isinstance(value, str):
            value = value.strip()
        x = float(value)
        if not math.isfinite(x):
            raise ValueError
        return x

    def contains(self, x) -> bool:
        if self.low is not None and (x < self.low or (self.low_open and x == self.low)):
            return False
        if self.high is not None and (x > self.high or (self.high_open and x == self.high)):
            return False
        return True

    def describe(self) -> str:
        what = "an integer" if self.kind is int else "a finite number"
        if self.low is not None and self.high is not None:
            lo = "(" if self.low_open else "["
            hi = ")" if self.high_open else "]"
            return f"{what} in {lo}{_fmt(self.low)}, {_fmt(self.high)}{hi}"
        if self.low is not None:
            return f"{what} {'>' if self.low_open else '>='} {_fmt(self.low)}"
        if self.high is not None:
            return f"{what} {'<' if self.high_open else '<='} {_fmt(self.high)}"
        return what


@dataclass(frozen=True)
class Options:
    """One of a fixed set of strings."""

    values: tuple[str, ...]

    def coerce(self, value):
        if not isinstance(value, str):
            raise TypeError
        return value.strip()

    def contains(self, x) -> bool:
        return x in self.values

    def describe(self) -> str:
        return "one of " + ", ".join(repr(v) for v in self.values)


@dataclass(frozen=True)
class Boolean:
    """True or false (also the strings true/false/yes/no/1/0)."""

    def coerce(self, value):
        if isinstance(value, bool):
            return value
        if isinstance(value, Integral) and value in (0, 1):
            return bool(value)
        if isinstance(value, str):
            v = value.strip().lower()
            if v in ("true", "yes", "1", "on"):
                return True
            if v in ("false", "no", "0", "off"):
                return False
        raise TypeError

    def contains(self, x) -> bool:
        return True

    def describe(self) -> str:
        return "true or false"


def _fmt(x) -> str:
    return f"{x:g}" if isinstance(x, float) else str(x)


def check(name: str, value, constraint, note: str = ""):
    """Return ``value`` coerced to the constraint's type, or raise ConfigError."""
    why = getattr(constraint, "why", "")
    notes = "; ".join(n for n in (note, why) if n)
    suffix = f" ({notes})" if notes else ""
    try:
        x = constraint.coerce(value)
    except (TypeError, ValueError, OverflowError):
        raise ConfigError(f"{name}={value!r}: must be {constraint.describe()}{suffix}") from None
    if not constraint.contains(x):
        raise ConfigError(f"{name}={value!r}: must be {constraint.describe()}{suffix}")
    return x
