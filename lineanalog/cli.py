"""The ``lineanalog`` command line.

Subcommands live in :mod:`lineanalog.commands`, one module each, found automatically: a module there defines
``register(subparsers)``, which adds its parser and sets ``handler`` to a function of the parsed arguments returning
an exit status.  Errors a user can cause (:class:`~lineanalog.errors.LineanalogError`) are printed as one message
and give exit status 1, never a traceback.
"""

from __future__ import annotations

import argparse
import importlib
import pkgutil
import sys
import warnings

from lineanalog import __version__
from lineanalog.errors import LineanalogError

__all__ = ["main", "build_parser"]


def build_parser() -> argparse.ArgumentParser:
    parser = argparse.ArgumentParser(
        prog="lineanalog",
        description="Electrical-analogue transmission-line networks for pulse waves in arterial trees.")
    parser.add_argument("--version", action="version", version=f"lineanalog {__version__}")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    from lineanalog import commands

    for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
        module = importlib.import_module(f"{commands.__name__}.{info.name}")
        if hasattr(module, "register"):
            module.register(subparsers)
    return parser


def main(argv=None) -> int:
    """Run the command line; returns the exit status (0 success, 1 bad input or unsolvable, 2 usage)."""
    parser = build_parser()
    args = parser.parse_args(argv)
    if not getattr(args, "handler", None):
        parser.print_help()
        return 2
    previous_format = warnings.formatwarning
    try:
        with warnings.catch_warnings():
            warnings.simplefilter("default")
            warnings.formatwarning = _format_warning  # one line per warning, without the source line
            return int(args.handler(args) or 0)
    except LineanalogError as error:
        print(f"lineanalog {args.command}: error: {error}", file=sys.stderr)
        return 1
    except KeyboardInterrupt:
        print("interrupted", file=sys.stderr)
        return 130
    finally:
        warnings.formatwarning = previous_format


def _format_warning(message, category, filename, lineno, line=None):
    return f"warning: {message}\n"


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
