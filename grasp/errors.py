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
        path: The file the name was read from, if any.
        key: The dotted key path of the name in that file (``"study.rank_by"``), if any.
        of: What the name belongs to (``"hand 'allegro_right'"``), if anything.
    """

    def __init__(
        self,
        kind: str,
        name: Any,
        known: Iterable[str],
        *,
        path: Any = None,
        key: str | None = None,
        of: str | None = None,
    ) -> None:
        self.kind = kind
        self.name = name
        self.known = tuple(known)
        self.path = path
        self.key = key
        self.of = of
        listed = ", ".join(repr(k) for k in self.known) or "none"
        where = f"{path}: " if path is not None else ""
        at = f"[{key}] " if key else ""
        owner = f" of {of}" if of else ""
        self.message = f"{where}{at}unknown {kind} {name!r}{owner}; known: {listed}"
        super().__init__(self.message)

    def at(self, path: Any = None, key: str | None = None) -> UnknownNameError:
        """The same error in a file (a file it names already is kept) at ``key`` (if given)."""
        return UnknownNameError(
            self.kind,
            self.name,
            self.known,
            path=self.path if self.path is not None else path,
            key=key or self.key,
            of=self.of,
        )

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


class MissingDependencyError(GraspError, ImportError):
    """An optional dependency is not installed; the message says which extra to install.

    Attributes:
        extra: The ``grasp[...]`` extra that provides it (``"viz"``, ``"dask"``).
    """

    def __init__(self, what: str, package: str, extra: str) -> None:
        self.extra = extra
        super().__init__(
            f"{what} needs the {package!r} package, which is not installed: "
            f"pip install 'grasp[{extra}]'",
            name=package,
        )


class OutputError(GraspError, OSError):
    """An output (a plot, a view, a results database) cannot be written.

    A read-only or full folder, a name that is a folder. The command line exits with code 4
    for it (and for any other ``OSError`` while writing), apart from bad input (2).
    """


class KinematicsError(GraspError):
    """A kinematic request cannot be met, e.g. the fingers cannot reach the object."""


class SolverError(GraspError):
    """A numerical solver failed in a way that is not an answer (not infeasibility)."""


class PlausibilityWarning(UserWarning):
    """A value is legal but almost certainly a mistake (a unit slip, an absurd size or load).

    The message gives the value, why it looks wrong and, where it fits, the likely fix
    ("did you mean mm?"). Turn it into an error with
    ``warnings.simplefilter("error", grasp.PlausibilityWarning)``.
    """


class MeshError(GraspError, ValueError):
    """A triangle mesh cannot be used as an object to grasp (:mod:`grasp.geometry.mesh`).

    Attributes:
        check: Which check failed: ``"unreadable"``, ``"empty"``, ``"watertight"``,
            ``"winding"``, ``"degenerate"`` or ``"units"``.
        path: The mesh file, if the mesh came from one.
    """

    CHECKS = ("unreadable", "empty", "watertight", "winding", "degenerate", "units")

    def __init__(self, check: str, message: str, *, path: Any = None) -> None:
        self.check = check
        self.path = path
        self.reason = message
        where = f"{path}: " if path is not None else ""
        super().__init__(f"{where}mesh {check}: {message}")


class MeshWarning(UserWarning):
    """A mesh was changed on load (``repair=True``): what was done is in the message."""
