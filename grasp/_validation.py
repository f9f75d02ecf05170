"""Small input checks shared by the public constructors.

Each check raises :class:`grasp.errors.ValidationError` naming the value and what was
expected; none uses ``assert``.
"""

from __future__ import annotations

import math
from typing import Any

import numpy as np
from numpy.typing import ArrayLike, NDArray

from grasp.errors import ValidationError


def _not_a_number(name: str, value: Any) -> None:
    """Raise for a bool or a string given for a number (``float`` would take both)."""
    if isinstance(value, (bool, np.bool_)):
        raise ValidationError(name, value, "a number, not a bool (True would be read as 1)")
    if isinstance(value, (str, bytes)):
        raise ValidationError(name, value, "a number, not a string (e.g. 0.01, not '0.01')")


def finite_float(name: str, value: Any) -> float:
    """Return ``value`` as a finite float or raise (bools and strings are refused)."""
    _not_a_number(name, value)
    try:
        x = float(value)
    except (TypeError, ValueError):
        raise ValidationError(name, value, "a real number") from None
    except OverflowError:  # an integer beyond the float range (e.g. 400 digits)
        raise ValidationError(name, _short(value), "a finite number") from None
    if not math.isfinite(x):
        raise ValidationError(name, value, "a finite number")
    return x


def _short(value: Any) -> str:
    """A long number shortened for a message: its first digits and its length."""
    text = str(value)
    return text if len(text) <= 24 else f"{text[:12]}... ({len(text)} digits)"


def positive(name: str, value: Any, unit: str = "") -> float:
    """Return ``value`` as a float > 0 or raise."""
    x = finite_float(name, value)
    if x <= 0.0:
        raise ValidationError(name, value, f"a number > 0{' ' + unit if unit else ''}")
    return x


def nonnegative(name: str, value: Any, unit: str = "") -> float:
    """Return ``value`` as a float >= 0 or raise."""
    x = finite_float(name, value)
    if x < 0.0:
        raise ValidationError(name, value, f"a number >= 0{' ' + unit if unit else ''}")
    return x


def in_range(name: str, value: Any, low: float, high: float, what: str = "") -> float:
    """Return ``value`` as a float in the closed interval ``[low, high]`` or raise."""
    x = finite_float(name, value)
    if not low <= x <= high:
        hint = f" ({what})" if what else ""
        raise ValidationError(name, value, f"a number in [{low:g}, {high:g}]{hint}")
    return x


def forces(name: str, value: ArrayLike) -> NDArray[np.float64]:
    """Return normal forces as a float array (any shape), rejecting NaN and N < 0 [N]."""
    try:
        arr = np.asarray(value, dtype=float)
    except (TypeError, ValueError, OverflowError):
        raise ValidationError(name, _short(value), "finite normal forces in N") from None
    if not np.all(np.isfinite(arr)):
        raise ValidationError(name, value, "finite normal forces in N")
    if np.any(arr < 0.0):
        bad = arr[arr < 0.0].flat[0]
        raise ValidationError(name, float(bad), "normal forces >= 0 N")
    return arr


def vector(name: str, value: Any, size: int) -> NDArray[np.float64]:
    """Return a finite float vector of length ``size`` or raise (no bools or strings)."""
    _not_a_number(name, value)
    try:
        kind = np.asarray(value).dtype.kind
    except (TypeError, ValueError, OverflowError):
        kind = "O"
    if kind in "bUS":
        raise ValidationError(name, value, f"a list of {size} numbers (not bools or strings)")
    try:
        arr = np.asarray(value, dtype=float).reshape(-1)
    except (TypeError, ValueError):
        raise ValidationError(name, value, f"a list of {size} numbers") from None
    except OverflowError:
        raise ValidationError(name, _short(value), f"{size} finite numbers") from None
    if arr.size != size:
        raise ValidationError(name, value, f"a list of {size} numbers, got {arr.size}")
    if not np.all(np.isfinite(arr)):
        raise ValidationError(name, value, f"{size} finite numbers")
    return arr


FIGURE_SUFFIXES = (".png", ".pdf", ".svg")
"""The file kinds a figure is written as (matplotlib's raster and vector formats)."""


def figure_path(name: str, value: Any) -> Any:
    """``value`` as a :class:`pathlib.Path` ending in one of :data:`FIGURE_SUFFIXES`.

    Raises:
        ValidationError: another suffix, or a folder that does not exist (named ``name``).
    """
    from pathlib import Path

    p = Path(value)
    if p.suffix.lower() not in FIGURE_SUFFIXES:
        kinds = f"{', '.join(FIGURE_SUFFIXES[:-1])} or {FIGURE_SUFFIXES[-1]}"
        raise ValidationError(name, str(p), f"a file ending in {kinds}")
    if not p.parent.is_dir():
        raise ValidationError(name, str(p), "a file in an existing folder")
    return p
