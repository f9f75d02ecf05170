"""The ``grasp`` command line: one module per subcommand, each with ``register(subparsers)``.

A subcommand module defines ``register(subparsers)`` that adds its parser and sets
``func`` (called with the parsed arguments, returning an exit code).
"""

from __future__ import annotations

import argparse
import importlib
import os
import sys
from collections.abc import Sequence

from grasp.errors import GraspError

#: Subcommand modules under grasp.cli, in the order ``--help`` lists them.
COMMANDS: tuple[str, ...] = ("solve", "design", "fit", "paper", "catalog", "schema", "simulate")


def build_parser() -> argparse.ArgumentParser:
    """The top-level parser with every subcommand registered."""
    from grasp import __version__

    parser = argparse.ArgumentParser(
        prog="grasp",
        description="Grip forces and fingertip design for robot hands with soft fingertips "
        "(SI units throughout: m, N, N·m, kg).",
    )
    parser.add_argument("--version", action="version", version=f"grasp {__version__}")
    sub = parser.add_subparsers(dest="command", metavar="COMMAND")
    for name in COMMANDS:
        importlib.import_module(f"grasp.cli.{name}").register(sub)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    """Run the command line; returns the process exit code (0 ok, 1 failed answer, 2 bad input)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if getattr(args, "func", None) is None:
        parser.print_help()
        return 2
    try:
        return int(args.func(args) or 0)
    except GraspError as exn:
        print(f"grasp {args.command}: error: {exn}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"grasp {args.command}: interrupted", file=sys.stderr)
        return 130
    except BrokenPipeError:  # e.g. `grasp solve --json | head`: the reader left, not an error
        try:  # keep Python's final flush from raising again at exit
            os.dup2(os.open(os.devnull, os.O_WRONLY), sys.stdout.fileno())
        except (OSError, ValueError, AttributeError):
            pass
        return 0


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
