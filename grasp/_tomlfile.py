"""Reading the library's TOML files (problems, studies, materials).

Errors name the file and the dotted key path.
"""

from __future__ import annotations

import sys
from collections.abc import Callable, Mapping, Sequence
from pathlib import Path
from typing import Any, TypeVar

from grasp.errors import ProblemFileError, UnknownNameError, ValidationError

if sys.version_info >= (3, 11):
    import tomllib
else:  # pragma: no cover
    import tomli as tomllib

T = TypeVar("T")


def fail(message: str, key: str) -> ProblemFileError:
    """A :class:`ProblemFileError` at ``key`` (the file is filled in by :func:`read`)."""
    return ProblemFileError(message, key=key)


def check_keys(table: Any, allowed: Sequence[str], where: str) -> Mapping[str, Any]:
    """Return ``table`` if it is a table whose keys are all in ``allowed``, else raise."""
    if not isinstance(table, Mapping):
        raise fail(f"expected a table, got {type(table).__name__}", where)
    for key in table:
        if key not in allowed:
            import difflib

            close = difflib.get_close_matches(str(key), list(allowed), n=1, cutoff=0.6)
            hint = f"; did you mean {close[0]!r}?" if close else ""
            raise fail(
                f"unknown key {key!r}{hint} (allowed: {', '.join(allowed)})", f"{where}.{key}"
            )
    return table


def _check_integers(value: Any, where: str) -> None:
    """Raise at the first integer beyond the range of floats (TOML integers are unbounded).

    Every number becomes a float somewhere; a 400-digit integer would raise OverflowError
    deep inside a reader instead of naming its key.
    """
    if isinstance(value, Mapping):
        for key, item in value.items():
            _check_integers(item, f"{where}.{key}" if where else str(key))
    elif isinstance(value, list):
        for i, item in enumerate(value):
            _check_integers(item, f"{where}[{i}]")
    elif isinstance(value, int) and not isinstance(value, bool):
        try:
            float(value)
        except OverflowError:
            digits = len(str(abs(value)))
            raise fail(
                f"an integer of {digits} digits is beyond the range of numbers (about 1e308)",
                where,
            ) from None


def read(path: str | Path, parse: Callable[[Mapping[str, Any], Path], T]) -> T:
    """Parse the TOML file at ``path`` with ``parse(data, path)``.

    Every :class:`ProblemFileError` raised by ``parse`` gets the file's path, and a
    :class:`ValidationError` becomes a ProblemFileError keyed by the value's name.

    Raises:
        ProblemFileError: unreadable file, malformed TOML, or a bad key or value.
    """
    path = Path(path)
    try:
        text = path.read_text(encoding="utf-8")
    except OSError as exn:
        raise ProblemFileError(f"cannot read the file: {exn.strerror}", path=path) from exn
    except UnicodeDecodeError as exn:  # TOML is UTF-8 text
        raise ProblemFileError(
            f"not UTF-8 text: byte 0x{exn.object[exn.start]:02x} at offset {exn.start} "
            "(TOML files are UTF-8; save the file as UTF-8)",
            path=path,
        ) from exn
    try:
        data = tomllib.loads(text)
    except tomllib.TOMLDecodeError as exn:
        raise ProblemFileError(f"malformed TOML: {exn}", path=path) from exn
    try:
        _check_integers(data, "")
        return parse(data, path)
    except ProblemFileError as exn:
        if exn.path is not None:
            raise
        raise ProblemFileError(exn.reason, path=path, key=exn.key) from exn
    except ValidationError as exn:
        raise ProblemFileError(str(exn), path=path, key=exn.name) from exn
    except UnknownNameError as exn:  # the same error, now naming the file
        if exn.path is not None:
            raise
        raise exn.at(path=path) from exn
