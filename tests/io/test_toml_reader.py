"""The TOML reader (lineanalog.io.toml_reader): ``tomli`` where installed, ``tomllib`` where not.  Both give the same
documents and, on malformed text, the same lineanalog error naming the file and the line; the one difference, TOML
1.1's extensions that ``tomli`` reads and Python 3.11's ``tomllib`` refuses, is shown as such."""

from __future__ import annotations

import random
import subprocess
import sys
import tomllib
from pathlib import Path

import pytest
import tomli

import lineanalog
from bad_netlists import SOURCE, netlist_error
from lineanalog.errors import NetlistError, StudyError
from lineanalog.io import toml_reader
from lineanalog.io.builder import NetworkBuilder
from lineanalog.model import schema
from lineanalog.study.spec import parse_study
from networks import tube_netlist

ROOT = Path(__file__).resolve().parents[2]
BUNDLED = sorted((ROOT / "netlists").rglob("*.toml"))
READERS = {"tomli": tomli, "tomllib": tomllib}

BASE = tube_netlist(end='kind = "resistance"\nresistance = 1e8')
BASE_LINES = BASE.count("\n")  # 20: a fault appended at the end is on line 21


@pytest.fixture(params=sorted(READERS))
def each_reader(request, monkeypatch):
    """The test runs once with each reader as the one lineanalog decodes with."""
    module = READERS[request.param]
    monkeypatch.setattr(toml_reader, "reader", module)
    monkeypatch.setattr(toml_reader, "DECODE_ERRORS", (module.TOMLDecodeError,))
    return request.param


def messages_with_each_reader(monkeypatch, read) -> dict:
    """``read()``'s lineanalog error message with each reader in turn."""
    found = {}
    for name, module in READERS.items():
        with monkeypatch.context() as m:
            m.setattr(toml_reader, "reader", module)
            m.setattr(toml_reader, "DECODE_ERRORS", (module.TOMLDecodeError,))
            with pytest.raises((NetlistError, StudyError)) as caught:
                read()
            found[name] = str(caught.value)
    return found


def test_tomli_is_the_reader_where_it_is_installed():
    assert toml_reader.reader is tomli
    assert toml_reader.DECODE_ERRORS == (tomli.TOMLDecodeError,)


def test_without_tomli_the_standard_library_reads_and_refuses_alike(tmp_path):
    """A fresh process where ``import tomli`` fails (as without the dependency) falls back to tomllib: it reads a
    bundled netlist, and refuses a malformed one with the message tomli gives here."""
    bad = tmp_path / SOURCE
    bad.write_text(BASE + "length = = 3\n")
    program = ("import sys; sys.modules['tomli'] = None\n"
               "import lineanalog\nfrom lineanalog.io import toml_reader\n"
               "print(toml_reader.reader.__name__)\n"
               "print(len(lineanalog.read_netlist(lineanalog.examples.path('stergiopulos1992-55')).vessels))\n"
               "try:\n    lineanalog.read_netlist(sys.argv[1])\n"
               "except lineanalog.errors.NetlistError as error:\n    print(error)\n")
    done = subprocess.run([sys.executable, "-c", program, str(bad)], capture_output=True, text=True, cwd=ROOT,
                          timeout=120)
    assert done.returncode == 0, done.stderr
    name, vessels, message = done.stdout.strip().splitlines()
    assert (name, vessels) == ("tomllib", "55")
    with pytest.raises(NetlistError) as here:
        lineanalog.read_netlist(bad)
    assert message == str(here.value)
    assert "line 21, column" in message


@pytest.mark.parametrize("path", BUNDLED, ids=lambda p: str(p.relative_to(ROOT / "netlists")))
def test_every_bundled_netlist_decodes_alike(path):
    text = path.read_text(encoding="utf-8")
    assert tomli.loads(text) == tomllib.loads(text)


def test_the_schema_examples_and_written_netlists_decode_alike():
    texts = [text for _, text in schema.EXAMPLES]
    texts += [lineanalog.read_netlist(path).to_toml() for path in BUNDLED[:6]]  # lineanalog's own writer
    for text in texts:
        assert tomli.loads(text) == tomllib.loads(text)


# Malformed TOML, one case per kind of decoder fault: (what, text, the line the message must name; None: the end of
# the document).  Each is valid
# TOML 1.0 up to its fault and keeps no TOML 1.1 extension, so both readers fail at the same character.
MALFORMED = [
    ("no value", BASE + "length = = 3\n", "line 21"),
    ("a key declared twice", BASE + "node = 'again'\n", "line 21"),
    ("a table declared twice", BASE + "[netlist]\n", "line 21"),
    ("an unclosed array", BASE + "[sites]\nx = [1, 2\ny = 3\n", "line 23"),  # the array goes on to line 23
    ("an unclosed inline table", BASE + "[sites]\nx = { a = 1 b = 2 }\n", "line 22"),
    ("an unterminated string", BASE + 'name = "tube\n', "line 21"),
    ("an unknown escape", BASE + 'name = "t\\qube"\n', "line 21"),
    ("a control character", BASE + 'name = "t\x01ube"\n', "line 21"),
    ("a day that does not exist", BASE + "[sites]\nx = 2026-02-30\n", "line 22"),
    ("a bare word", BASE + "[sites]\nx = tube\n", "line 22"),
    ("a statement without a key", BASE + "= 3\n", "line 21"),
    ("two values on a line", BASE + "[sites]\nx = 1 2\n", "line 22"),
    ("a truncated header", BASE + "[[vessel", None),
    ("a fault on the first line", "[netlist\n" + BASE, "line 1"),
]


@pytest.mark.parametrize("what, text, place", MALFORMED, ids=[c[0] for c in MALFORMED])
def test_malformed_toml_gets_one_message_naming_file_and_line_with_either_reader(monkeypatch, what, text, place):
    messages = messages_with_each_reader(monkeypatch, lambda: lineanalog.parse_netlist(text, source=SOURCE))
    assert messages["tomli"] == messages["tomllib"]
    message = messages["tomli"]
    assert message.startswith(f"{SOURCE}: not valid TOML: "), message
    assert message.endswith("(at end of document)") if place is None else f"(at {place}, column " in message, message


@pytest.mark.parametrize("what, text, place", MALFORMED[:4], ids=[c[0] for c in MALFORMED[:4]])
def test_files_builders_and_study_files_refuse_alike(monkeypatch, tmp_path, what, text, place):
    """The other three ways in: a netlist file, ``NetworkBuilder.from_toml`` and a study file."""
    path = tmp_path / SOURCE
    path.write_text(text)
    ways = {"file": lambda: lineanalog.read_netlist(path),
            "builder": lambda: NetworkBuilder.from_toml(text, source=SOURCE),
            "study": lambda: parse_study(text, source=SOURCE)}
    for way, read in ways.items():
        messages = messages_with_each_reader(monkeypatch, read)
        assert messages["tomli"] == messages["tomllib"], way
        assert messages["tomli"].startswith(f"{path if way == 'file' else SOURCE}: not valid TOML: "), way
        assert f"(at {place}, column " in messages["tomli"], way


@pytest.mark.parametrize("text, line", [
    (BASE + "[sites]\ndeep = " + "[" * 100_000 + "\n", 22),           # unclosed: tomllib recurses, tomli stops at 400
    (BASE + "[sites]\ndeep = " + "[" * 500 + "]" * 500 + "\n", 22),  # closed but beyond tomli's 400 levels
    (BASE + "[sites]\ndeep = " + "[" * 40 + "]" * 40 + "\n", 22),    # read by both, refused by the depth check
])
def test_deep_nesting_gets_the_nesting_message_with_either_reader(monkeypatch, text, line):
    messages = messages_with_each_reader(monkeypatch, lambda: lineanalog.parse_netlist(text, source=SOURCE))
    assert messages["tomli"] == messages["tomllib"]
    assert f"line {line}: arrays or inline tables nested more than" in messages["tomli"]


def test_random_faults_get_the_same_message_from_both_readers(monkeypatch):
    """Seeded random edits of a netlist without inline tables, by characters that make no TOML 1.1 extension (no
    '{', no backslash, no ':'): each edited text reads to the same network, or is refused with the same message,
    with either reader.  (Which case each edit falls in is not chosen; about half are refused.)"""
    alphabet = list("[]\"'=,.#\n 019eE+-_abT")
    rng = random.Random(2024)
    outcomes = {"same network": 0, "same refusal": 0}
    for _ in range(300):
        text = BASE
        for _ in range(rng.randint(1, 3)):
            i = rng.randrange(len(text))
            text = text[:i] + rng.choice(alphabet) + text[i + rng.randint(0, 1):]
        results = {}
        for name, module in READERS.items():
            with monkeypatch.context() as m:
                m.setattr(toml_reader, "reader", module)
                m.setattr(toml_reader, "DECODE_ERRORS", (module.TOMLDecodeError,))
                try:
                    results[name] = lineanalog.parse_netlist(text, source=SOURCE).vessels
                except NetlistError as error:
                    results[name] = str(error)
        assert results["tomli"] == results["tomllib"], text
        outcomes["same refusal" if isinstance(results["tomli"], str) else "same network"] += 1
    assert min(outcomes.values()) > 0, outcomes  # both sides of the comparison were exercised


def test_what_the_standard_library_reads_tomli_reads_alike():
    """TOML 1.1 extends 1.0: every seeded random edit of a bundled netlist that tomllib decodes, tomli decodes to
    the same document (edits by any TOML character, inline tables and escapes included)."""
    alphabet = list("[]{}\"'=,.#\n\\ 019eE+-_:abTZ")
    rng = random.Random(7)
    texts = [path.read_text(encoding="utf-8") for path in BUNDLED]
    decoded = 0
    for _ in range(400):
        text = rng.choice(texts)
        i = rng.randrange(len(text))
        text = text[:i] + rng.choice(alphabet) + text[i + rng.randint(0, 1):]
        try:
            document = tomllib.loads(text)
        except tomllib.TOMLDecodeError:
            continue
        assert tomli.loads(text) == document
        decoded += 1
    assert decoded > 0


@pytest.mark.parametrize("what, fragment", [
    ("an inline table over two lines", 'inflow = { t = [0.0, 0.5],\n flow = [0, 1e-6], units = ["s", "m^3/s"] }'),
    ("a trailing comma in an inline table", 'inflow = { t = [0.0, 0.5], flow = [0, 1e-6], units = ["s", "m^3/s"], }'),
])
def test_toml_1_1_reads_with_tomli_and_is_refused_naming_the_line_by_tomllib(monkeypatch, what, fragment):
    """The one difference between the readers is the language: tomli (2.5, the version required) reads TOML 1.1,
    Python 3.11's tomllib TOML 1.0.  Without tomli, such a netlist gets the usual error naming the file and line."""
    text = BASE + fragment + "\n"
    one_line = lineanalog.parse_netlist(text.replace(",\n", ",").replace(", }", " }"), source=SOURCE)
    assert lineanalog.parse_netlist(text, source=SOURCE).to_toml() == one_line.to_toml()  # tomli: as TOML 1.0
    with monkeypatch.context() as m:
        m.setattr(toml_reader, "reader", tomllib)
        m.setattr(toml_reader, "DECODE_ERRORS", (tomllib.TOMLDecodeError,))
        message = netlist_error(text)
    assert message.startswith(f"{SOURCE}: not valid TOML: ") and f"(at line {BASE_LINES + 1}, column" in message


def test_the_reader_in_use_refuses_with_a_netlist_error(each_reader):
    with pytest.raises(NetlistError, match=r"^bad\.toml: not valid TOML: Invalid value \(at line 21, column 10\)$"):
        lineanalog.parse_netlist(BASE + "length = = 3\n", source=SOURCE)
