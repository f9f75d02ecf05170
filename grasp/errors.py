"""Exceptions raised by grasp.

Every error the library raises on purpose derives from :class:`GraspError`, and each
subclass carries the data that failed, so callers can react without parsing messages.
Bad *values* also derive from :class:`ValueError` and unknown *names* from
:class:`KeyError`, so generic handlers keep working.
"""

from __future__ import annotations

from collections.abc import Iterable
from typing import Any


class GraspError(Exception):
    """Root of every exception raised on purpose by grasp."""


class ValidationError(GraspError, ValueError):
    """A value is outside what the library accepts.

    Attributes:
        name: What the value is (a parameter name, or a key path in a problem file).
        value: The offending value.
        expected: A short description of what was expected.
    """

    def __init__(self, name: str, value: Any, expected: str, *, detail: str = "") -> None:
        self.name = name
        self.value = value
        self.expected = expected
        message = f"{name} = {value!r} is invalid: expected {expected}"
        if detail:
            message += f" ({detail})"
        super().__init__(message)


class UnknownNameError(GraspError, KeyError):
    """A name (material, hand, finger, shape, model...) is not known.

    Attributes:
        kind: What kind of name was looked up, e.g. ``"material"``.
        name: The name that was asked for.
        known: The names that are known.
    """

    def __init__(self, kind: str, name: Any, known: Iterable[str]) -> None:
        self.kind = kind
        self.name = name
        self.known = tuple(known)
        listed = ", ".join(repr(k) for k in self.known) or "none"
        self.message = f"unknown {kind} {name!r}; known: {listed}"
        super().__init__(self.message)

    def __str__(self) -> str:  # KeyError would wrap the message in quotes
        return self.message


class ProblemFileError(GraspError, ValueError):
    """A problem, material or study file cannot be read or is malformed.

    Attributes:
        path: The file, if known.
        key: The dotted key path that is wrong (``"fingertip.radius"``), if known.
    """

    def __init__(self, message: str, *, path: Any = None, key: str | None = None) -> None:
        self.path = path
        self.key = key
        self.reason = message
        where = f"{path}: " if path is not None else ""
        at = f"[{key}] " if key else ""
        super().__init__(f"{where}{at}{message}")


class KinematicsError(GraspError):
    """A kinematic request cannot be met, e.g. the fingers cannot reach the object."""


class SolverError(GraspError):
    """A numerical solver failed in a way that is not an answer (not infeasibility)."""


class MissingExtraError(GraspError, ImportError):
    """An optional dependency is not installed.

    Attributes:
        extra: The ``pip install 'grasp[extra]'`` extra that provides it.
        package: The missing package.
    """

    def __init__(self, package: str, extra: str, what: str) -> None:
        self.package = package
        self.extra = extra
        super().__init__(
            f"{what} needs the {package!r} package, which is not installed; "
            f"install it with: pip install 'grasp[{extra}]'"
        )
