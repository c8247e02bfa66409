"""The TOML decoder every netlist and study file is read with: ``tomli`` where it is installed, else the standard
library's ``tomllib``.

``tomli`` is the package ``tomllib`` was taken from: the same parser and messages, compiled with mypyc in its wheels
for CPython on the common platforms.  Measured in one process on this project's machine
(``benchmarks/build_speed.py``, ``tomli`` 2.5.0, Python 3.11), it decodes the bundled netlists 2.3–4.7 times
faster than ``tomllib``, a 100-vessel tree 3.1 times (1.5 against 4.8 ms), where decoding had been half of reading
it.  It is a dependency of lineanalog; ``tomllib`` remains the reader where it is missing.

Both raise ``TOMLDecodeError`` (a :class:`ValueError`) whose text is the fault and its place, ``"Invalid value (at
line 3, column 9)"`` or ``"... (at end of document)"``, worded alike by the two: the callers turn it into their one
lineanalog error naming the file, the same message with either reader.

The one difference is the language: ``tomli`` 2.5 (the version required; 2.2 did not) reads TOML 1.1
(newlines, comments and a trailing comma inside inline tables, the ``\\e`` and ``\\xHH`` escapes, times
without seconds), which Python 3.11's ``tomllib`` (TOML 1.0) refuses, and an inline table left open is reported
where 1.1 finds it unclosed (at the end of the text rather than at the line's end).  A netlist in TOML 1.0, as
every one lineanalog writes, reads the same with both.
"""

from __future__ import annotations

try:
    import tomli as reader
except ImportError:  # lineanalog installed without its dependencies, or run from a bare checkout
    import tomllib as reader

__all__ = ["loads", "reader", "DECODE_ERRORS"]

# (tomllib is not imported beside tomli: 3-4 ms of every command's start-up)
DECODE_ERRORS: tuple[type[ValueError], ...] = (reader.TOMLDecodeError,)
"""The decode error of :data:`reader` (``reader.TOMLDecodeError``), in a tuple to catch; a test that sets
:data:`reader` sets this beside it."""


def loads(text: str) -> dict:
    """The document of TOML ``text``, decoded by :data:`reader`.

    Raises one of :data:`DECODE_ERRORS` for text that is not TOML, or :class:`RecursionError` for text nested
    deeper than the reader recurses (``tomli`` refuses more than 400 levels so; the netlist reader refuses more than
    32 before that, naming the line).

    Examples
    --------
    >>> loads('a = 1\\nb = { c = "d" }')
    {'a': 1, 'b': {'c': 'd'}}
    >>> try:
    ...     loads("a = = 1")
    ... except DECODE_ERRORS as error:
    ...     print(error)
    Invalid value (at line 1, column 5)
    """
    return reader.loads(text)
