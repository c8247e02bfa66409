"""The netlist reader under hostile input (issue 22): each class of exception the fuzzer (tools/fuzz.py) saw escape
parse_netlist and parse_document, and each value that passed the schema but left floating point in the solve, as
its smallest reproducer.  Every one must be a single NetlistError naming the file, the table and the field, with a
message of bounded length."""

from __future__ import annotations

import datetime
import re

import pytest

from lineanalog.errors import NetlistError
from lineanalog.io import netlist as reader  # its limits are read inside the tests (absent without the patch)
from lineanalog.io.netlist import parse_document, parse_netlist
from networks import tube_netlist

SOURCE = "fuzz.toml"
BASE = tube_netlist(units="CGS", title="tube", density="1.05", frequencies="[0, 5]",
                    vessel="length = 20\narea = 1.0\nwave_speed = 500")


def refused(text_or_document, *fragments) -> str:
    parse = parse_netlist if isinstance(text_or_document, str) else parse_document
    with pytest.raises(NetlistError) as caught:
        parse(text_or_document, source=SOURCE)
    message = str(caught.value)
    assert message.startswith(f"{SOURCE}: "), message
    for fragment in fragments:
        assert fragment in message, message
    assert len(message) < 600, message
    return message


def document(**changes) -> dict:
    """The base netlist as a document, with top-level tables or keys of them replaced: ``netlist={"units": []}``
    updates [netlist]; a non-dict value replaces the whole entry."""
    import tomllib

    doc = tomllib.loads(BASE)
    for key, value in changes.items():
        if isinstance(value, dict) and isinstance(doc.get(key), dict):
            doc[key].update(value)
        else:
            doc[key] = value
    return doc


def test_the_base_netlist_reads():
    assert parse_netlist(BASE, source=SOURCE).vessels[0].name == "tube"


# --- nesting: the TOML reader recursed until RecursionError ------------------------------------------------------
@pytest.mark.parametrize("value", ["[" * 500 + "]" * 500, "{ a = " * 300 + "1" + " }" * 300,
                                   "[{ a = " * 200 + "1" + " }]" * 200])
def test_deep_nesting_is_refused_before_the_toml_reader(value):
    refused(f"deep = {value}\n" + BASE, "line 1: arrays or inline tables nested more than 32 deep")


def test_nesting_in_strings_and_comments_does_not_count():
    text = BASE.replace('title = "tube"', 'title = "' + "[" * 100 + '"  # ' + "{" * 100)
    assert parse_netlist(text, source=SOURCE).title == "[" * 100
    assert reader.MAX_NESTING == 32


# --- wrong types deep inside --------------------------------------------------------------------------------------
@pytest.mark.parametrize("changes, fragments", [
    ({"netlist": {"units": ["CGS"]}}, ("[netlist], field 'units': unknown unit system ['CGS']",)),  # unhashable
    ({"netlist": {"units": {}}}, ("[netlist], field 'units'",)),
    ({"losses": 1}, ("[losses]: expected a table, got 1",)),                                     # not iterable
    ({"losses": float("inf")}, ("[losses]: expected a table",)),
    ({"netlist": {"references": 1}}, ("field 'references': expected a list of strings",)),      # not iterable
    ({"netlist": {"references": datetime.datetime(1979, 5, 27)}}, ("field 'references'",)),
    ({"netlist": {"references": [1, 2]}}, ("field 'references'",)),
    ({"netlist": {"title": [1]}}, ("[netlist], field 'title': expected a string",)),          # kept as a list
    ({"netlist": {"description": 5}}, ("[netlist], field 'description': expected a string",)),
    ({"analysis": [1, 2]}, ("[analysis]: must be a table",)),
    ({"netlist": {1: "x"}}, ("[netlist], field '1': unknown key",)),                            # difflib TypeError
])
def test_wrong_types_are_netlist_errors(changes, fragments):
    refused(document(**changes), *fragments)


def test_a_vessel_with_wrong_types():
    doc = document()
    doc["vessel"][0]["losses"] = [float("nan")]
    refused(doc, "vessel 'tube' losses: expected a table, got [nan]")
    doc = document()
    doc["vessel"][0]["area"] = {"kind": ["constant"], "value": 1}
    refused(doc, "vessel 'tube', field 'area.kind': profile kind ['constant'] is not one of")  # unhashable
    doc = document()
    doc["vessel"][0]["description"] = {"a": 1}
    refused(doc, "vessel 'tube', field 'description': expected a string")


def test_a_document_that_is_not_a_table():
    refused([1, 2], "expected a netlist document (a table), got list")
    with pytest.raises(NetlistError, match="expected netlist text"):
        parse_netlist(b"[netlist]", source=SOURCE)


@pytest.mark.parametrize("edit, fragments", [
    (lambda t: t.replace("frequencies = [0, 5]", "frequencies = [0, " + "9" * 400 + "]"),
     ("[analysis], field 'frequencies'",)),                                                  # OverflowError
    (lambda t: t.replace("area = 1.0", "area = { kind = \"polynomial\", ref = 1, coefficients = [1, " + "9" * 400
                         + "] }"), ("field 'area.coefficients'",)),
])
def test_integers_beyond_floating_point_are_refused(edit, fragments):
    refused(edit(BASE), *fragments)


def test_messages_stay_short_whatever_the_value():
    # the repr of a value nested 5000 deep raised RecursionError inside the message; a huge list made a huge one
    deep = 1
    for _ in range(5000):
        deep = [deep]
    doc = document()
    doc["source"]["table"] = [deep]
    refused(doc, "[source], field 'table': each row must be [f, amplitude, phase]")
    doc = document(analysis={"frequencies": [0.0] * 10**5 + [[1]]})
    refused(doc, "[analysis], field 'frequencies'")


# --- values that pass the schema but leave floating point in the solve ------------------------------------------
@pytest.mark.parametrize("edit, field", [
    (lambda t: t.replace("wave_speed = 500", 'young_modulus = "5e-324 Pa"\nthickness = 0.1\n'
                         'wall_law = "moens-korteweg"'), "young_modulus"),   # openBF's E = 5e-324: run crashed
    (lambda t: t.replace("area = 1.0", "radius = 1e308"), "radius"),         # R0 = 1e308
    (lambda t: t.replace("area = 1.0", "area = 1e-300"), "area"),            # subnormal areas, a NaN answer
    (lambda t: t.replace("density = 1.05", "density = 1e-308"), "density"),  # residuals of 1 (a wrong answer)
    (lambda t: t.replace('kind = "flow"', 'kind = "flow"\namplitude = -1e-308'), "amplitude"),  # residuals 3e-2
    (lambda t: t.replace('kind = "flow"', 'kind = "pressure"\nimpedance = "1e308 Pa*s/m^3"'), "impedance"),
    (lambda t: t.replace("wave_speed = 500", "wave_speed = { kind = \"table\", positions = [0, 20], "
                         "values = [6.5e-298, 325] }"), "wave_speed.values"),   # residuals 2e-10
])
def test_values_outside_the_floating_point_range_are_refused(edit, field):
    message = refused(edit(BASE), f"field '{field}'", "outside the range where the solve stays in floating point")
    assert re.search(r"from 1e-30 to 1e\+30 in SI", message)
    assert reader.SI_RANGE == (1e-30, 1e30)


def test_zero_and_the_ends_of_the_range_are_accepted():
    text = BASE.replace("[[termination]]\nnode = \"out\"\nkind = \"matched\"",
                        "[[termination]]\nnode = \"out\"\nkind = \"windkessel\"\nr1 = 0\nr2 = \"1e30 Pa*s/m^3\"\n"
                        "compliance = \"1e-30 m^3/Pa\"")
    network = parse_netlist(text, source=SOURCE)
    assert network.terminations["out"].r2 == 1e30 and network.terminations["out"].compliance == 1e-30


def test_a_polynomial_whose_minimum_cannot_be_found_is_refused():
    text = BASE.replace("area = 1.0", 'area = { kind = "polynomial", ref = 1, coefficients = [1e308, 1e-300, 1e308] }')
    refused(text, "field 'area'", "cannot be found in floating point")  # LinAlgError from np.roots before
