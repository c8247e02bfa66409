"""What the tests of malformed netlists share: a variant of a good netlist, the one named error a bad one gets, and
the CLI's exit without a traceback.

Imported by name as ``networks.py`` is (``from bad_netlists import ...``; pytest puts ``tests/`` on ``sys.path``).
Each test file keeps its own good netlist and its table of cases (name, netlist text, phrases that must all appear
in the message), so that a case still reads as the netlist it breaks.
"""

from __future__ import annotations

import subprocess
import sys

import pytest

import lineanalog
from lineanalog.errors import NetlistError

SOURCE = "bad.toml"  # the file name the messages are asked to begin with


def replace_once(good: str, old: str, new: str) -> str:
    """``good`` with its first ``old`` replaced by ``new``; ``old`` must be there (a case that changed nothing would
    test the good netlist)."""
    assert old in good, old
    return good.replace(old, new, 1)


def netlist_error(text: str) -> str:
    """The message of the :class:`NetlistError` that parsing ``text`` (as file :data:`SOURCE`) raises."""
    with pytest.raises(NetlistError) as caught:
        lineanalog.parse_netlist(text, source=SOURCE)
    return str(caught.value)


def check_message(text: str, phrases) -> None:
    """``text`` is refused with one message that names the file first and holds every one of ``phrases``."""
    message = netlist_error(text)
    assert message.startswith(f"{SOURCE}: "), message
    for phrase in phrases:
        assert phrase in message, f"{phrase!r} not in {message!r}"


def distinct_messages(cases) -> int:
    """How many different messages the cases' netlists get (one each: no two faults may read alike)."""
    return len({netlist_error(text) for _, text, _ in cases})


def cli_refusal(tmp_path, text: str, command: str = "check", *extra: str) -> str:
    """Run ``lineanalog command`` on ``text`` written to a file; it must exit 1 with no traceback.  Returns its
    stderr."""
    path = tmp_path / SOURCE
    path.write_text(text)
    result = subprocess.run([sys.executable, "-W", "error", "-m", "lineanalog", command, str(path), *extra],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr
    return result.stderr
