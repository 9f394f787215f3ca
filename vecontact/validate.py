"""Field checks shared by every section of a case (the case and both solvers).

Each check takes the dotted field name first, so that a
:class:`~vecontact.errors.CaseError` names the entry (``numerics.dr``),
returns the validated value, and never imports a solver.
"""

from __future__ import annotations

import dataclasses
import difflib
import logging
import math
from typing import Any

import numpy as np

from vecontact.errors import CaseError

__all__ = [
    "check_keys",
    "choice",
    "dataclass_from_dict",
    "deprecated",
    "integer",
    "interval",
    "number",
    "optional_positive",
    "positive",
    "settings_from_dict",
]

#: the logger of deprecation messages (the CLI prints WARNING records on stderr)
deprecation_log = logging.getLogger("vecontact.deprecation")
_said: set[str] = set()


def deprecated(old: str, new: str, detail: str = "") -> None:
    """Say once per process that ``old`` is deprecated in favour of ``new``.

    A logged warning, not an error: old case files keep working
    (docs/interface.md), with the same numbers.
    """
    text = f"{old} is deprecated; use {new}" + (f" ({detail})" if detail else "")
    if text not in _said:
        _said.add(text)
        deprecation_log.warning("%s", text)


def number(name: str, value: Any, expected: str = "a number") -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.floating | np.integer):
        raise CaseError(name, f"must be {expected}, got {value!r}")
    value = float(value)
    if math.isnan(value):
        raise CaseError(name, f"must be {expected}, got NaN")
    return value


def positive(name: str, value: Any, *, allow_inf: bool = False) -> float:
    value = number(name, value, "a number > 0" + (" (inf allowed)" if allow_inf else ""))
    if math.isinf(value) and not allow_inf:
        raise CaseError(name, f"must be finite and > 0, got {value}")
    if not value > 0:
        raise CaseError(name, f"must be > 0, got {value:g}")
    return value


def interval(name: str, value: Any, lo: float, hi: float, *, open_lo: bool = False) -> float:
    """A number in [lo, hi] (or (lo, hi] with ``open_lo``)."""
    text = f"{'(' if open_lo else '['}{lo:g}, {hi:g}]"
    v = number(name, value, f"a number in {text}")
    if not ((lo < v) if open_lo else (lo <= v)) or not v <= hi:
        raise CaseError(name, f"must be in {text}; got {v:g}")
    return v


def integer(name: str, value: Any, lo: int, hi: int | None = None) -> int:
    """An integer >= lo (and <= hi when given); booleans are not integers."""
    ok = isinstance(value, int) and not isinstance(value, bool) and value >= lo
    if hi is None:
        if not ok:
            raise CaseError(name, f"must be an integer >= {lo}; got {value!r}")
    elif not (ok and value <= hi):
        raise CaseError(name, f"must be an integer in [{lo}, {hi}]; got {value!r}")
    return value


def optional_positive(name: str, value: Any) -> float | None:
    return None if value is None else positive(name, value)


def choice(name: str, value: Any, choices: tuple[str, ...]) -> str:
    if value not in choices:
        hint = difflib.get_close_matches(str(value), choices, n=1)
        extra = f" (did you mean {hint[0]!r}?)" if hint else ""
        raise CaseError(name, f"must be one of {', '.join(map(repr, choices))}; got {value!r}{extra}")
    return value


def check_keys(section: str, d: Any, allowed: tuple[str, ...]) -> None:
    """Refuse a non-table or an unknown key, suggesting the closest valid one."""
    if not isinstance(d, dict):
        raise CaseError(section, f"must be a table, got {type(d).__name__}")
    for key in d:
        if key not in allowed:
            hint = difflib.get_close_matches(key, allowed, n=1)
            extra = f"; did you mean {hint[0]!r}?" if hint else f"; allowed: {', '.join(allowed)}"
            raise CaseError(f"{section}.{key}", f"unknown key{extra}")


def dataclass_from_dict(cls, section: str, d: dict):
    """``cls(**d)`` after refusing keys that are not fields of ``cls``."""
    names = tuple(f.name for f in dataclasses.fields(cls))
    check_keys(section, d, names)
    return cls(**d)


def settings_from_dict(cls, section: str, d: dict):
    """A solver's settings dataclass from its case section.

    Keys renamed by the class (``cls.RENAMED = {old: new}``) are read as
    the new key, with a deprecation message; giving both is an error.
    """
    check_keys(section, d, tuple(f.name for f in dataclasses.fields(cls))
               + tuple(getattr(cls, "RENAMED", {})))
    d = dict(d)
    for old, new in getattr(cls, "RENAMED", {}).items():
        if old in d:
            if new in d:
                raise CaseError(f"{section}.{old}", f"is the old name of {section}.{new}; "
                                "give only one of them")
            deprecated(f"{section}.{old}", f"{section}.{new}")
            d[new] = d.pop(old)
    return cls(**d)
