"""The ``grasp`` command line: one module per subcommand, each with ``register(subparsers)``.

A subcommand module defines ``register(subparsers)`` that adds its parser and sets
``func`` (called with the parsed arguments, returning an exit code).

Start-up stays fast: :func:`main` imports only the module of the subcommand that was asked
for; the others appear in ``grasp --help`` through their one-line summaries in
:data:`SUMMARIES` (a test checks these against the modules' own help strings).
"""

from __future__ import annotations

import argparse
import importlib
import logging
import os
import sys
import warnings
from collections.abc import Sequence
from typing import Any

from grasp.errors import GraspError

# The command line's linear algebra is small (hand placement's least squares: a few hundred
# rows, tens of unknowns), where BLAS threads only cost; on a machine whose cores are busy,
# OpenBLAS's waiting threads made those SVDs 100 times slower (docs/performance.md). Set
# before numpy loads (grasp.cli does not import it); a user's own setting wins.
for _var in ("OPENBLAS_NUM_THREADS", "MKL_NUM_THREADS"):
    os.environ.setdefault(_var, "1")

#: Subcommand modules under grasp.cli, in the order ``--help`` lists them.
COMMANDS: tuple[str, ...] = (
    "solve",
    "design",
    "fit",
    "paper",
    "catalog",
    "schema",
    "simulate",
    "fidelity",
    "synthesize",
)

#: Subcommand -> (module under grasp.cli that registers it, the help line of ``--help``).
SUMMARIES: dict[str, tuple[str, str]] = {
    "solve": ("solve", "optimal grip forces and joint torques for a problem file"),
    "design": (
        "design",
        "sweep a fingertip design study (shape, size, material, friction) over tasks",
    ),
    "fit": ("fit", "fit a = c N^γ to (force, half-width) data from a CSV file"),
    "paper": ("paper", "redraw the seed paper's Figs 5-13 and print the Table II cross-check"),
    "hands": (
        "catalog",
        "list the hands of the registry (fingers, joints, torque limits, sources)",
    ),
    "materials": (
        "catalog",
        "list the fingertip materials (power laws at the reference size, sources)",
    ),
    "schema": ("schema", "print the JSON Schema of a file format or JSON output"),
    "simulate": (
        "simulate",
        "solve a problem file and check in MuJoCo that the forces hold the object",
    ),
    "fidelity": (
        "fidelity",
        "check the soft-contact model against Drake's hydroelastic contact (or MuJoCo)",
    ),
    "synthesize": ("synthesize", "choose grasps that need the least grip force (soft contacts)"),
}

_LOG_FORMAT = "grasp: %(name)s: %(message)s"
VERBOSE_HELP = "log what the solver and the sweep decide on stderr (-vv: debug details)"


def _requested(argv: Sequence[str]) -> str | None:
    """The subcommand named on the command line (the first word not starting with '-')."""
    for word in argv:
        if not word.startswith("-"):
            return word if word in SUMMARIES else None
    return None


def build_parser(command: str | None = "*") -> argparse.ArgumentParser:
    """The top-level parser.

    Args:
        command: The subcommand to register in full (its module is imported); every other
            subcommand gets a stub that only shows its summary in ``--help``. ``"*"``
            (the default) registers every subcommand in full; ``None`` none of them.
    """
    from grasp._version import __version__

    parser = argparse.ArgumentParser(
        prog="grasp",
        description="Grip forces and fingertip design for robot hands with soft fingertips "
        "(SI units throughout: m, N, N·m, kg).",
        epilog="Run 'grasp COMMAND --help' for a command's options.",
    )
    parser.add_argument("--version", action="version", version=f"grasp {__version__}")
    parser.add_argument(
        "-v",
        "--verbose",
        action="count",
        default=0,
        help=VERBOSE_HELP,
    )
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    full = {module for module, _ in SUMMARIES.values()} if command == "*" else set()
    if command in SUMMARIES:
        full.add(SUMMARIES[command][0])
    done: set[str] = set()
    for name, (module, summary) in SUMMARIES.items():
        if module in full:
            if module not in done:
                importlib.import_module(f"grasp.cli.{module}").register(sub)
                done.add(module)
        else:
            sub.add_parser(name, help=summary, add_help=False)
    for name, subparser in sub.choices.items():  # `grasp solve -v` works as `grasp -v solve`
        if SUMMARIES.get(name, ("",))[0] in full:
            subparser.add_argument(
                "-v", "--verbose", action="count", default=argparse.SUPPRESS, help=VERBOSE_HELP
            )
    return parser


class _StderrHandler(logging.StreamHandler):
    """A handler that writes to whatever ``sys.stderr`` is at the time of the record."""

    def __init__(self) -> None:
        super().__init__()
        self.setFormatter(logging.Formatter(_LOG_FORMAT))

    @property
    def stream(self):  # noqa: ANN201
        return sys.stderr

    @stream.setter
    def stream(self, value) -> None:  # noqa: ANN001
        pass


def _configure_output(command: str, verbose: int) -> None:
    """Log to stderr at the asked verbosity; print warnings as one line each."""
    level = logging.WARNING if verbose <= 0 else logging.INFO if verbose == 1 else logging.DEBUG
    logger = logging.getLogger("grasp")
    if not any(isinstance(h, _StderrHandler) for h in logger.handlers):
        logger.addHandler(_StderrHandler())
    logger.setLevel(level)
    # A sweep solves once per row: its solver lines only with -vv, the sweep's plan with -v.
    per_row = command == "design" and verbose == 1
    logging.getLogger("grasp.solvers").setLevel(logging.WARNING if per_row else logging.NOTSET)

    def show(message, category, filename, lineno, file=None, line=None):  # noqa: ANN001
        print(f"grasp {command}: warning: {message}", file=sys.stderr)

    warnings.showwarning = show


#: Exit code of a command that could not write its output (a read-only or full folder):
#: not bad input (2) and not an answer (0, 1, 3). docs/getting-started.md lists them all.
EXIT_IO_ERROR = 4


def io_error_line(command: str, exn: OSError) -> str:
    """The one-line message of an I/O error: the file and the operating system's reason."""
    if isinstance(exn, GraspError):  # OutputError: its message names the file already
        return f"grasp {command}: error: {exn}"
    where = exn.filename if exn.filename is not None else "output"
    reason = exn.strerror or type(exn).__name__
    return f"grasp {command}: error: cannot write {where}: {reason}"


def write_json(path: Any, data: Any) -> None:
    """Write ``data`` as JSON to ``path`` whole or not at all (a reader never sees half).

    Through ``PATH.tmp`` and a rename. Raises ``OutputError`` naming ``path`` (exit 4), with
    the temporary file removed, when it cannot be written.
    """
    import json
    from pathlib import Path

    from grasp.errors import OutputError

    path = Path(path)
    tmp = path.with_name(path.name + ".tmp")
    try:
        tmp.write_text(json.dumps(data, indent=2, allow_nan=False) + "\n", encoding="utf-8")
        os.replace(tmp, path)
    except OSError as exn:
        if tmp.is_file():
            tmp.unlink()  # the half-step leaves nothing behind
        reason = exn.strerror or type(exn).__name__
        raise OutputError(f"cannot write {path}: {reason}") from exn


def cli_words(text: str) -> str:
    """``text`` with Python's ``method='ipopt'`` written as the option ``--method ipopt``."""
    import re

    return re.sub(r"method='([a-z_]+)'", r"--method \1", text)


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the process exit code.

    0 ok, 1 no answer (infeasible or failed), 2 bad input, 3 a feasible point that is not
    certified, 4 an output that could not be written (:data:`EXIT_IO_ERROR`), 130
    interrupted.

    ``grasp`` without a command prints the help and exits 0.
    """
    argv = list(sys.argv[1:] if argv is None else argv)
    parser = build_parser(_requested(argv))
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 0
    _configure_output(args.command, args.verbose)
    try:
        return int(args.func(args) or 0)
    except BrokenPipeError:  # e.g. `grasp solve --json | head`: the reader left, not an error
        try:  # keep Python's final flush from raising again at exit
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError, AttributeError):
            pass
        return 0
    except OSError as exn:  # a plot, view or database that cannot be written (OutputError)
        print(io_error_line(args.command, exn), file=sys.stderr)
        return EXIT_IO_ERROR
    except GraspError as exn:
        print(f"grasp {args.command}: error: {cli_words(str(exn))}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"grasp {args.command}: interrupted", file=sys.stderr)
        return 130


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
