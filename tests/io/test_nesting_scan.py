"""The nesting scan (io.netlist._check_nesting) runs only where it can refuse something: when the TOML reader fails,
or when the decoded document nests tables and arrays more than MAX_NESTING deep.  Its depth (brackets outside
strings and comments) is never more than the document's container depth, so skipping it for a shallower document
refuses nothing it would have: these tests show each side of that rule gives the scan's own answer."""

import tomllib

import pytest

from lineanalog.errors import NetlistError
from lineanalog.io import netlist as reader
from lineanalog.io.netlist import parse_netlist
from networks import tube_netlist

BASE = tube_netlist(frequencies="[1]")


@pytest.mark.parametrize("depth", [reader.MAX_NESTING + 1, 60])
def test_nesting_the_reader_accepts_is_still_refused_by_line(depth):
    """Arrays 33 and 60 deep decode (no RecursionError, no TOML error), and the scan still names the line."""
    value = "[" * depth + "]" * depth
    text = BASE + f"[sites]\ndeep = {value}\n"
    tomllib.loads(text)  # the reader itself takes it
    with pytest.raises(NetlistError, match=f"line 21: arrays or inline tables nested more than {reader.MAX_NESTING}"):
        parse_netlist(text, source="deep.toml")


def test_nesting_at_the_limit_passes_the_scan():
    value = "[" * reader.MAX_NESTING + "]" * reader.MAX_NESTING
    with pytest.raises(NetlistError) as caught:  # refused later, by the schema, not by the scan
        parse_netlist(BASE + f"[sites]\ndeep = {value}\n", source="deep.toml")
    assert "nested more than" not in str(caught.value)


def test_deep_dotted_tables_are_scanned_and_pass():
    """A header of 40 dotted keys makes dicts 40 deep with one pair of brackets: the scan runs and finds depth 1,
    so the schema's message is the one given."""
    header = ".".join(f"k{i}" for i in range(40))
    with pytest.raises(NetlistError) as caught:
        parse_netlist(BASE + f"[{header}]\nx = 1\n", source="dotted.toml")
    assert "nested more than" not in str(caught.value) and "unknown key" in str(caught.value)


def test_invalid_toml_nested_deep_gets_the_nesting_message_first():
    text = BASE + "[sites]\ndeep = " + "[" * 40 + "\n"  # unclosed: not valid TOML, and 40 deep
    with pytest.raises(NetlistError, match="line 21: arrays or inline tables nested more than"):
        parse_netlist(text, source="bad.toml")


@pytest.mark.parametrize("depth", [0, 1, 5, 32, 33])
def test_container_depth(depth):
    value = "[" * depth + "1" + "]" * depth if depth else "1"
    assert reader._deeper_than(tomllib.loads(f"a = {value}"), reader.MAX_NESTING) == (depth > reader.MAX_NESTING)
