"""The fuzzer's newer mutation classes (tools/fuzz.py, issue 22), one example each: inflow tables and files, [sites],
outflow pressures, r1 = "matched" misuse and the NetworkBuilder called with wrong types.  Each is one LineanalogError
saying what was expected, bounded in length, or a sound answer."""

from __future__ import annotations

import numpy as np
import pytest

import lineanalog
from lineanalog.errors import LineanalogError, NetlistError
from lineanalog.io import waveforms
from lineanalog.io.builder import NetworkBuilder
from networks import tube_netlist

NETLIST = tube_netlist(density="1060", vessel="length = 0.2\narea = 1e-4\nwave_speed = 5",
                       end='kind = "resistance"\nresistance = 1e8')


def parsed(extra: str, folder=None):
    return lineanalog.parse_netlist(NETLIST + extra, source="case.toml", folder=folder)


@pytest.mark.parametrize("table, message", [
    ("{ t = [0.0, 0.3, 0.1], flow = [0, 1, 0] }", "times must increase strictly"),
    ("{ t = [0.0, 0.3, 0.8], flow = [0, nan, 0] }", "expected a finite number"),
    ("{ t = [0.8, 0.4, 0.0], flow = [0, 1, 0] }", "times must increase strictly"),  # a negative period
    ("{ t = [0.0], flow = [1.0] }", "at least two rows"),
    ("{ t = [0.0, 0.5], flow = [1.0] }", "one flow per time"),
    ("{ t = [0.0, 0.5], flow = [0, 1], units = ['s', 'mmHg'] }", "inflow.units"),
])
def test_a_bad_inline_inflow_is_refused_naming_the_field(table, message):
    with pytest.raises(NetlistError, match=message) as caught:
        parsed(f"inflow = {table}\n")
    assert str(caught.value).startswith("case.toml: [source], field 'inflow")


def test_an_inline_inflow_of_bare_numbers_reads_as_one_by_one():
    # the bulk conversion of bare numbers (10^5 rows took 7.7 s one by one) gives the same SI values: a flow of
    # 400 ml/s is 4e-4 m^3/s, the product of the same two doubles either way
    network = parsed("inflow = { t = [0.0, 0.1, 0.3, 0.8], flow = [0, 400, 50.5, 0], units = ['s', 'ml/s'] }\n")
    t, q = network.source.inflow_waveform()
    assert t.tolist() == [0.0, 0.1, 0.3, 0.8]
    assert q.tolist() == [0.0, 400 * 1e-6, 50.5 * 1e-6, 0.0]
    assert q.tolist() == [lineanalog.model.units.to_si(f"{x} ml/s", "flow") for x in (0, 400, 50.5, 0)]


def test_an_inline_inflow_beyond_the_row_limit_is_refused_at_once():
    n = waveforms.MAX_WAVEFORM_ROWS + 1
    rows = ", ".join("0" for _ in range(n))
    with pytest.raises(NetlistError, match=f"{n:,} values, more than the 100,000 rows"):
        parsed(f"inflow = {{ t = [{rows}], flow = [{rows}] }}\n")


def test_an_inflow_file_too_large_or_with_a_huge_field_is_refused_briefly(tmp_path):
    big = tmp_path / "big.csv"
    big.write_bytes(b"t [s],Q [ml/s]\n" + b"0.000001,1\n" * (waveforms.MAX_WAVEFORM_BYTES // 11 + 1))
    with pytest.raises(LineanalogError, match="more than a waveform file may have"):
        parsed(f"inflow = '{big}'\n")
    long = tmp_path / "long.csv"
    long.write_text("t [s],Q [ml/s]\n0," + "9" * 300_000 + "\n0.5,1\n", encoding="utf-8")
    with pytest.raises(LineanalogError) as caught:  # 1e300000 is inf: the field cut in the message
        parsed(f"inflow = '{long}'\n")
    assert "every value must be a finite number" in str(caught.value) and len(str(caught.value)) < 400


def test_more_rows_than_the_limit_in_a_small_file_are_refused():
    text = "t [s],Q [ml/s]\n" + "".join(f"{k},1\n" for k in range(waveforms.MAX_WAVEFORM_ROWS + 1))
    with pytest.raises(LineanalogError, match="more than 100,000 rows"):
        waveforms.parse_inflow(text, "many.csv")


@pytest.mark.parametrize("site, message", [
    ("{ vessel = 'nowhere', s = 0.1 }", "nowhere"),
    ("{ vessel = 'tube', s = 1.0 }", "tube"),
    ("{ vessel = 'tube', s = -0.1 }", "tube"),
    ("{ vessel = 'tube', s = '150%' }", "150%"),
    ("'carotid'", "sites"),
    ("{ vessel = 'tube' }", "s"),
])
def test_a_bad_site_is_refused_naming_it(site, message):
    with pytest.raises(NetlistError, match=message) as caught:
        parsed(f"[sites]\ncarotid = {site}\n")
    assert str(caught.value).startswith("case.toml:")


@pytest.mark.parametrize("termination, message", [
    ("outflow_pressure = nan", "finite"),
    ("outflow_pressure = '1e40 Pa'", "outside the range"),
])
def test_a_bad_outflow_pressure_is_refused(termination, message):
    text = NETLIST.replace('resistance = 1e8\n', f'resistance = 1e8\n{termination}\n')
    with pytest.raises(NetlistError, match=message):
        lineanalog.parse_netlist(text, source="case.toml")


def test_an_outflow_pressure_on_an_open_end_is_refused():
    text = NETLIST.replace('kind = "resistance"\nresistance = 1e8\n', 'kind = "open"\noutflow_pressure = 1333\n')
    with pytest.raises(NetlistError, match="takes no outflow pressure"):
        lineanalog.parse_netlist(text, source="case.toml")


def test_a_negative_outflow_pressure_is_a_steady_state_below_the_reference():
    # a venous pressure below the reference is physical (a suction), and solved: P = p_out everywhere at 0 Hz
    from lineanalog.frequency.outflow import outflow_state

    text = NETLIST.replace('resistance = 1e8\n', 'resistance = 1e8\noutflow_pressure = -1333\n')
    state = outflow_state(lineanalog.parse_netlist(text, source="case.toml"))
    assert np.allclose(state.pressure_nodes.real, -1333.0, rtol=1e-13, atol=0)  # one p_out: rounding only


@pytest.mark.parametrize("termination, message", [
    ('kind = "resistance"\nresistance = "matched"', "resistance"),
    ('kind = "windkessel"\nr1 = "Matched"\nr2 = 1e9\ncompliance = 1e-9', "r1"),
])
def test_matched_where_it_does_not_belong_is_refused(termination, message):
    text = NETLIST.replace('kind = "resistance"\nresistance = 1e8', termination)
    with pytest.raises(NetlistError, match=message):
        lineanalog.parse_netlist(text, source="case.toml")


@pytest.mark.parametrize("call", [
    lambda b: b.frequencies(1),  # TypeError: 'int' object is not iterable, before
    lambda b: b.frequencies([float("nan")]),
    lambda b: b.blood([1]),
    lambda b: b.vessel("new", "out", "end", length="1 furlong", radius=0.005, wave_speed=5),
    lambda b: b.windkessel("out", {}, 1e9, 1e-9),
    lambda b: b.impedance("out", "table"),
    lambda b: b.site("s", "tube", [0.1]),
    lambda b: b.discretisation(cells="many"),
    lambda b: b.site([], "tube", "50%"),  # TypeError: unhashable type: 'list', before (fuzz seed 2028)
])
def test_the_builder_called_with_wrong_types_gives_one_lineanalog_error(call):
    builder = NetworkBuilder.from_toml(NETLIST, source="case.toml")
    with pytest.raises(LineanalogError):
        call(builder).build(source="case.toml")
