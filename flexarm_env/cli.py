"""The ``flexarm`` console entry point.

Each subcommand lives in its own module under :mod:`flexarm_env.commands` and exposes
``add_parser(subparsers)``; the parser it adds sets ``func`` to a callable taking the parsed
arguments and returning an exit status. Heavy imports (matplotlib, scipy.integrate) happen inside
those callables so that ``flexarm --help`` stays fast.

Errors a user can cause (a missing or unreadable file, an invalid config, a bad option value,
a size beyond :mod:`flexarm_env.limits`) print one line on stderr and exit with status 2; they
never print a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import math
import sys
from collections.abc import Sequence

from flexarm_env import __version__
from flexarm_env.config import ConfigError

#: Subcommand modules, in the order ``--help`` lists them.
COMMAND_MODULES = ("modes", "simulate", "reproduce")


class UsageError(Exception):
    """A user error detected after argument parsing (bad value, file exists, ...)."""


def positive_float(value: str, option: str) -> float:
    """``value`` as a finite number > 0, else a :class:`UsageError` naming ``option``."""
    try:
        x = float(value)
    except ValueError:
        raise UsageError(f"{option} must be a positive number, got {value!r}") from None
    if not (math.isfinite(x) and x > 0):
        raise UsageError(f"{option} must be a positive number, got {value!r}")
    return x


def positive_int(value: str | None, option: str) -> int | None:
    """``value`` as an integer >= 1 (None stays None), else a :class:`UsageError`."""
    if value is None:
        return None
    try:
        n = int(value)
    except ValueError:
        raise UsageError(f"{option} must be an integer >= 1, got {value!r}") from None
    if n < 1:
        raise UsageError(f"{option} must be an integer >= 1, got {value!r}")
    return n


def option_error(exc: ConfigError, option: str, value: str) -> UsageError:
    """``exc`` (about a config key an option overrides) restated for the command-line
    ``option`` and the ``value`` given."""
    return UsageError(f"{option} {exc.problem}, got {value!r}")


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="flexarm",
        description=(
            "Two-link flexible manipulator with bending and torsion (FEM, coupled "
            "rigid-flexible Lagrangian dynamics): modal analysis, simulation and the "
            "paper reproduction."
        ),
    )
    parser.add_argument("--version", action="version", version=f"flexarm {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND", required=True)
    for name in COMMAND_MODULES:
        try:
            module = importlib.import_module(f"flexarm_env.commands.{name}")
        except ModuleNotFoundError as exc:  # a command not written yet
            if exc.name != f"flexarm_env.commands.{name}":
                raise
            continue
        module.add_parser(subparsers)
    return parser


def main(argv: Sequence[str] | None = None) -> int:
    parser = build_parser()
    args = parser.parse_args(argv)
    try:
        status = args.func(args)
    except (ConfigError, UsageError) as exc:
        print(f"flexarm {args.command}: error: {exc}", file=sys.stderr)
        return 2
    except FileNotFoundError as exc:
        name = exc.filename if exc.filename is not None else str(exc)
        print(f"flexarm {args.command}: error: no such file: {name}", file=sys.stderr)
        return 2
    except OSError as exc:  # a directory given as a file, no permission, disk full, ...
        where = f": {exc.filename}" if exc.filename is not None else ""
        print(f"flexarm {args.command}: error: {exc.strerror or exc}{where}", file=sys.stderr)
        return 2
    except KeyboardInterrupt:
        print(f"flexarm {args.command}: interrupted", file=sys.stderr)
        return 130
    return int(status or 0)


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
