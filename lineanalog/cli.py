"""The ``lineanalog`` command line.

Subcommands live in :mod:`lineanalog.commands`, one module each, found automatically: a module there defines
``register(subparsers)``, which adds its parser and sets ``handler`` to a function of the parsed arguments returning
an exit status.

The command line never prints a traceback:

- an error a user can cause (:class:`~lineanalog.errors.LineanalogError`, an output that cannot be written
  included) is printed as one message, exit status 1;
- any other exception is a bug: one line saying so, with the name of a log file holding the full trace
  (``lineanalog-error-YYYYmmdd-HHMMSS.log`` in the folder above the ``-o`` output, else in the current folder),
  exit status 1; with ``--debug`` the trace goes to stderr instead;
- Ctrl-C (SIGINT) and SIGTERM unwind the command (every staging folder is removed, earlier results stay as they
  were) and exit quietly with 130 and 143;
- a reader that stops reading (``lineanalog run bifurcation | head -1``) ends the command quietly, exit status 0.

A warning (a cell count below its cutoff, a resonance on the grid, ...) is printed once on stderr as one line,
``warning: ...``, and the command goes on, whatever warning filters the interpreter was given.  With
``LINEANALOG_STRICT_WARNINGS`` set (to anything but 0, false, no) the command keeps the filters it inherits instead:
the test suite sets it, so that its ``error`` filter raises a warning a command emits out of :func:`main`, traceback
and all, and a test that means to provoke one asserts it with ``pytest.warns``.
"""

from __future__ import annotations

import argparse
import contextlib
import importlib
import importlib.util
import os
import pkgutil
import shlex
import signal
import sys
import threading
import time
import traceback
import warnings
from pathlib import Path

from lineanalog import __version__
from lineanalog.errors import LineanalogError, Terminated

__all__ = ["main", "build_parser", "strict_warnings", "LOG_PREFIX"]

LOG_PREFIX = "lineanalog-error-"
"""Log files of unexpected errors are ``{LOG_PREFIX}YYYYmmdd-HHMMSS.log``."""

def build_parser(argv=None) -> argparse.ArgumentParser:
    """The parser of every subcommand; with ``argv``, of the one it names when a module of that name registers it
    (``lineanalog run ...`` imports ``commands/run.py`` only: the fourteen modules and their parsers had cost
    15–30 ms of every start), else of all (a misspelt command is told the choices)."""
    parser = argparse.ArgumentParser(
        prog="lineanalog",
        description="Electrical-analogue transmission-line networks for pulse waves in arterial trees.")
    parser.add_argument("--version", action="version", version=f"lineanalog {__version__}")
    parser.add_argument("--debug", action="store_true",
                        help="on an unexpected error, print the full traceback to stderr instead of a log file")
    subparsers = parser.add_subparsers(dest="command", metavar="COMMAND")
    from lineanalog import commands

    named = _named_command(argv)
    if named is not None and importlib.util.find_spec(f"{commands.__name__}.{named}") is not None:
        _register(f"{commands.__name__}.{named}", subparsers)
    if named not in subparsers.choices:
        for info in sorted(pkgutil.iter_modules(commands.__path__), key=lambda m: m.name):
            if info.name != named:
                _register(f"{commands.__name__}.{info.name}", subparsers)
    for subparser in subparsers.choices.values():  # --debug also after the command's name
        subparser.add_argument("--debug", action="store_true", default=argparse.SUPPRESS,
                               help="on an unexpected error, print the full traceback to stderr")
    return parser


def _named_command(argv):
    """The module name of the command ``argv`` names (its first word that is not an option), or None."""
    for word in argv or ():
        if not word.startswith("-"):
            return word if word.isidentifier() and not word.startswith("_") else None
    return None


def _register(module_name: str, subparsers) -> None:
    module = importlib.import_module(module_name)
    if hasattr(module, "register"):
        module.register(subparsers)


def main(argv=None) -> int:
    """Run the command line; returns the exit status (0 success, 1 bad input, an output that cannot be written, an
    unsolvable problem or an internal error, 2 usage, 130 interrupted, 143 terminated)."""
    argv = list(sys.argv[1:] if argv is None else argv)
    from lineanalog.compiled import announce_compilation

    announce_compilation()  # a first run compiles for a minute: say so on stderr, not sit silent
    try:
        with _terminate_as_interrupt():
            parser = build_parser(argv)
            args = parser.parse_args(argv)
            args.argv = argv
            if not getattr(args, "handler", None):
                parser.print_help()
                return 2
            status = _run(args)
            sys.stdout.flush()  # here, so that a reader gone away is seen while it can be handled
            return status
    except BrokenPipeError:
        _stdout_to_devnull()
        return 0
    except Terminated as stop:
        return 128 + stop.signal
    except KeyboardInterrupt:
        return 130


def strict_warnings() -> bool:
    """True when ``LINEANALOG_STRICT_WARNINGS`` is set (to anything but 0, false, no): a command keeps the warning
    filters it inherits, and a warning those filters make an error leaves :func:`main` as the exception it is."""
    return os.environ.get("LINEANALOG_STRICT_WARNINGS", "").strip().lower() not in ("", "0", "false", "no")


def _run(args) -> int:
    command = f"lineanalog {args.command}"
    previous_format = warnings.formatwarning
    strict = strict_warnings()
    try:
        with warnings.catch_warnings():
            if not strict:  # shown once, whatever -W or PYTHONWARNINGS said: a user's warning never stops a command
                warnings.simplefilter("default")
            warnings.formatwarning = _format_warning  # one line per warning, without the source line
            return int(args.handler(args) or 0)
    except Warning as warning:
        if strict:  # an inherited filter made it an error (the test suite's "error"): the caller asked for it
            raise
        return _internal_error(args, command, warning)
    except LineanalogError as error:
        _one_line(f"{command}: error: {error}")
        if getattr(args, "debug", False):
            traceback.print_exc(file=sys.stderr)
        return 1
    except (BrokenPipeError, KeyboardInterrupt):
        raise
    except OSError as error:
        if error.filename is None:
            return _internal_error(args, command, error)
        from lineanalog.io.files import output_error

        _one_line(f"{command}: error: {output_error(error)}")
        if getattr(args, "debug", False):
            traceback.print_exc(file=sys.stderr)
        return 1
    except Exception as error:  # a bug: one line here, the trace in a log file
        return _internal_error(args, command, error)
    finally:
        warnings.formatwarning = previous_format


def _one_line(text: str) -> None:
    print(" ".join(str(text).split("\n")).rstrip(), file=sys.stderr)


def _internal_error(args, command: str, error: BaseException) -> int:
    what = f"{type(error).__name__}: {error}" if str(error) else type(error).__name__
    what = " ".join(what.split())
    if len(what) > 300:
        what = what[:297] + "..."
    if getattr(args, "debug", False):
        traceback.print_exc(file=sys.stderr)
        _one_line(f"{command}: internal error: {what} (a bug in lineanalog: please report it with the traceback "
                  "above)")
        return 1
    log = _write_log(args, error)
    where = f"the full traceback is in {log}" if log else "no log file could be written; --debug prints the trace"
    _one_line(f"{command}: internal error: {what} (a bug in lineanalog: please report it; {where})")
    return 1


def log_folder(args) -> Path:
    """Where the log of an unexpected error goes: the folder above the ``-o`` output (the output itself is left
    as it was), or the current folder when the command has no ``-o``."""
    output = getattr(args, "output", None)
    if not output:
        return Path.cwd()
    folder = Path(os.path.abspath(output)).parent
    while not folder.is_dir() and folder.parent != folder:
        folder = folder.parent
    return folder


def _write_log(args, error: BaseException):
    """Write the trace of ``error`` with the command line and versions; returns the path, or None."""
    stamp = time.strftime("%Y%m%d-%H%M%S")
    text = "".join([
        f"lineanalog {__version__}, Python {sys.version.split()[0]} on {sys.platform}\n",
        f"command: lineanalog {shlex.join(str(a) for a in getattr(args, 'argv', []))}\n",
        f"folder: {os.getcwd()}\n",
        f"time: {time.strftime('%Y-%m-%d %H:%M:%S %z')}\n\n",
        *traceback.format_exception(type(error), error, error.__traceback__),
    ])
    for folder in dict.fromkeys([log_folder(args), Path.cwd(), Path(_temporary_folder())]):
        for attempt in range(100):
            path = folder / f"{LOG_PREFIX}{stamp}{'' if attempt == 0 else f'-{attempt}'}.log"
            try:
                with open(path, "x", encoding="utf-8") as handle:
                    handle.write(text)
            except FileExistsError:
                continue
            except OSError:
                break
            return _shown(path)
    return None


def _temporary_folder() -> str:
    import tempfile

    return tempfile.gettempdir()


def _shown(path: Path) -> str:
    try:
        return str(path.relative_to(Path.cwd()))
    except ValueError:
        return str(path)


@contextlib.contextmanager
def _terminate_as_interrupt():
    """SIGTERM raises :class:`~lineanalog.errors.Terminated` (a KeyboardInterrupt) while the command runs, so that
    it unwinds as Ctrl-C does; the previous handler is put back afterwards."""
    if threading.current_thread() is not threading.main_thread():
        yield
        return
    previous = signal.getsignal(signal.SIGTERM)

    def terminate(number, frame):
        raise Terminated(number)

    signal.signal(signal.SIGTERM, terminate)
    try:
        yield
    finally:
        if previous is not None:
            signal.signal(signal.SIGTERM, previous)


def _stdout_to_devnull() -> None:
    """The reader of stdout went away: send what is left to /dev/null, so that the interpreter's flush at exit
    does not fail again."""
    with contextlib.suppress(OSError, ValueError, AttributeError):
        devnull = os.open(os.devnull, os.O_WRONLY)
        os.dup2(devnull, sys.stdout.fileno())
        os.close(devnull)


def _format_warning(message, category, filename, lineno, line=None):
    return f"warning: {message}\n"


if __name__ == "__main__":  # pragma: no cover
    sys.exit(main())
