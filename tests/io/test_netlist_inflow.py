"""``[source] inflow``: a netlist names its inflow over one beat, as a CSV beside it or an inline table."""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pytest

import lineanalog
from lineanalog.errors import InputFileError, NetlistError
from lineanalog.io.waveforms import read_inflow
from networks import tube_netlist

NETLIST = tube_netlist(units="{units}", density="1060", vessel="length = 0.2\narea = 1e-4\nwave_speed = 5",
                       end='kind = "resistance"\nresistance = 1e8', source='kind = "{kind}"\n{inflow}')

CSV = "# a beat\nt [s],Q [ml/s]\n0,0\n0.1,300\n0.3,20\n0.9,0\n"


def netlist(inflow: str, *, units="SI", kind="flow") -> str:
    return NETLIST.format(units=units, kind=kind, inflow=inflow)


def test_a_file_beside_the_netlist(tmp_path, monkeypatch):
    folder = tmp_path / "tree"
    folder.mkdir()
    (folder / "beat.csv").write_text(CSV)
    (folder / "tree.toml").write_text(netlist('inflow = "beat.csv"'))
    monkeypatch.chdir(tmp_path)  # elsewhere: the path is the netlist's folder's, not the current directory's
    source = lineanalog.read_netlist("tree/tree.toml").source
    t, q = read_inflow(folder / "beat.csv")
    got = source.inflow_waveform()
    np.testing.assert_array_equal(got[0], t)
    np.testing.assert_array_equal(got[1], q)
    assert source.inflow_origin == str(Path("tree") / "beat.csv")  # as the netlist was named: relative
    assert source.amplitude == 1.0  # the frequency-domain excitation is unchanged


def test_a_netlist_from_a_string_reads_relative_to_the_current_directory(tmp_path, monkeypatch):
    (tmp_path / "beat.csv").write_text(CSV)
    monkeypatch.chdir(tmp_path)
    source = lineanalog.parse_netlist(netlist('inflow = "beat.csv"')).source
    assert source.inflow_origin == str(tmp_path / "beat.csv")
    # one unit conversion, a rounding (abs=0: at 3e-4 m³/s approx's default abs=1e-12 would allow 3e-9)
    assert source.inflow[1][1] == pytest.approx(300e-6, rel=1e-15, abs=0)


def test_a_folder_given_to_the_parser(tmp_path, monkeypatch):
    """A netlist changed in memory (say, a bundled one) says where its relative inflow is."""
    (tmp_path / "beat.csv").write_text(CSV)
    monkeypatch.chdir(tmp_path.parent)
    text = netlist('inflow = "beat.csv"')
    assert lineanalog.parse_netlist(text, folder=tmp_path).source.inflow_origin == str(tmp_path / "beat.csv")
    assert lineanalog.parse_netlist(text, source="elsewhere/x.toml", folder=tmp_path).source.inflow is not None
    with pytest.raises(NetlistError, match="relative to the folder given"):
        lineanalog.parse_netlist(text, folder=tmp_path / "nowhere")


def test_a_missing_file_names_both_files(tmp_path):
    path = tmp_path / "tree.toml"
    path.write_text(netlist('inflow = "nowhere.csv"'))
    with pytest.raises(NetlistError) as info:
        lineanalog.read_netlist(path)
    message = str(info.value)
    for piece in (str(path), "[source]", "field 'inflow'", str(tmp_path / "nowhere.csv"), "not found",
                  "relative to the netlist's folder"):
        assert piece in message
    with pytest.raises(NetlistError, match="relative to the current directory"):
        lineanalog.parse_netlist(netlist('inflow = "nowhere-at-all.csv"'))


def test_a_bad_csv_names_the_netlist_the_csv_and_its_line(tmp_path):
    (tmp_path / "beat.csv").write_text("t [s],Q [ml/s]\n0,1\n0.5,2\n0.4,3\n")
    path = tmp_path / "tree.toml"
    path.write_text(netlist('inflow = "beat.csv"'))
    with pytest.raises(InputFileError) as info:
        lineanalog.read_netlist(path)
    message = str(info.value)
    for piece in (str(path), "[source]", "'inflow'", str(tmp_path / "beat.csv"), "line 4", "increase strictly"):
        assert piece in message


@pytest.mark.parametrize("units, inflow, expected", [
    ("SI", 'inflow = { t = [0, 0.4, 1], flow = [0, 5e-4, 0] }', [0, 5e-4, 0]),
    ("CGS", 'inflow = { t = [0, 0.4, 1], flow = [0, 500, 0] }', [0, 5e-4, 0]),  # bare numbers in ml/s
    ("SI", 'inflow = { t = [0, 400, 1000], flow = [0, 30, 0], units = ["ms", "l/min"] }', [0, 5e-4, 0]),
    ("SI", 'inflow = { t = ["0 s", "400 ms", 1], flow = ["0 ml/s", "500 ml/s", 0] }', [0, 5e-4, 0]),
], ids=["SI", "CGS", "units", "strings"])
def test_an_inline_table(units, inflow, expected):
    source = lineanalog.parse_netlist(netlist(inflow, units=units), source="inline.toml").source
    t, q = source.inflow_waveform()
    np.testing.assert_allclose(t, [0, 0.4, 1], rtol=1e-15)  # ms -> s: 1 rounding + the literal's, <= 1 ε = 2.2e-16
    # <= 6 roundings (the factors 1e-3, 1/60, 1e-6, the product, the literal 5e-4), half an ulp each: 3 ε = 6.7e-16;
    # was rtol=1e-14 (45 ε); 4e-15 leaves 6x; atol 0: the zero rows stay exactly 0
    np.testing.assert_allclose(q, expected, rtol=4e-15)
    assert source.inflow_origin == "inline table in inline.toml"


def test_sources_stay_hashable_and_compare_by_value():
    text = netlist('inflow = { t = [0, 0.4, 1], flow = [0, 5e-4, 0] }')
    a, b = (lineanalog.parse_netlist(text, source="x.toml").source for _ in range(2))
    assert a == b and hash(a) == hash(b)
    assert a != lineanalog.parse_netlist(netlist(""), source="x.toml").source
    assert isinstance(a.inflow[0], tuple) and isinstance(a.inflow[0][0], float)


@pytest.mark.parametrize("inflow, kind, pieces", [
    ('inflow = "beat.csv"', "pressure", ["field 'inflow'", "kind = 'flow'"]),
    ("inflow = 3", "flow", ["field 'inflow'", "an inline table", "got a int"]),
    ('inflow = ""', "flow", ["field 'inflow'", "empty"]),
    ('inflow = "."', "flow", ["field 'inflow'", "is a folder"]),
    ("inflow = { t = [0, 1], flow = [0, 1, 2] }", "flow", ["'inflow'", "t has 2 values and flow 3"]),
    ("inflow = { t = [0], flow = [0] }", "flow", ["'inflow'", "at least two rows"]),
    ("inflow = { t = [0, 0.5, 0.4], flow = [0, 1, 2] }", "flow", ["'inflow.t'", "increase strictly", "t[2]"]),
    ("inflow = { t = [0, 1], q = [0, 1] }", "flow", ["[source] inflow", "q", "expected one of: t, flow, units"]),
    ('inflow = { t = [0, 1], flow = [0, 1], units = ["s"] }', "flow", ["'inflow.units'", "two unit names"]),
    ('inflow = { t = [0, 1], flow = [0, 1], units = ["s", "mmHg"] }', "flow", ["'inflow.units'", "mmHg"]),
    ('inflow = { t = [0, "1 mmHg"], flow = [0, 1] }', "flow", ["'inflow.t'", "mmHg"]),
    ('inflow = { t = [0, 1], flow = "0, 1" }', "flow", ["'inflow.flow'", "expected a list"]),
    ("inflow = { t = [0, 1], flow = [0, nan] }", "flow", ["'inflow.flow'", "finite"]),
], ids=["pressure-source", "number", "empty", "folder", "lengths", "one-row", "order", "unknown-key", "units-count",
        "units-dimension", "value-dimension", "not-a-list", "nan"])
def test_errors_name_the_place_and_what_was_expected(tmp_path, monkeypatch, inflow, kind, pieces):
    monkeypatch.chdir(tmp_path)
    (tmp_path / "beat.csv").write_text(CSV)
    with pytest.raises(NetlistError) as info:
        lineanalog.parse_netlist(netlist(inflow, kind=kind), source="bad.toml")
    message = str(info.value)
    assert message.startswith("bad.toml: [source]")
    for piece in pieces:
        assert piece in message


def test_a_name_the_system_cannot_look_up_is_refused_by_name():
    # 1000 characters: longer than any file name a system allows (NAME_MAX is 255 on Linux), so the look-up itself
    # fails (ENAMETOOLONG), which Python 3.11's Path.exists raises instead of answering False
    with pytest.raises(NetlistError, match=r"field 'inflow'.*cannot be looked up"):
        lineanalog.parse_netlist(netlist(f'inflow = "{"q" * 1000}.csv"'))
