"""Importers: openBF YAML (lineanalog.io.openbf) and CSV segment lists (lineanalog.io.segments), and the
``lineanalog import`` command.  Round trips (import -> write netlist -> read -> same solution) and one test per
documented quirk of each format."""

from __future__ import annotations

import math
import os
import tomllib
from pathlib import Path

import numpy as np
import pytest

import lineanalog
from conftest import REFERENCE_DATA
from lineanalog.analysis import comparison
from lineanalog.cli import main
from lineanalog.errors import InputFileError
from lineanalog.io.netlist import dump_netlist, parse_document, read_netlist, write_netlist
from lineanalog.io.openbf import EMPIRICAL_THICKNESS, empirical_thickness, openbf_document, read_openbf
from lineanalog.io.segments import parse_header, read_segments, segments_document

yaml = pytest.importorskip("yaml")

REFERENCE = REFERENCE_DATA
F = [0.0, 1.0, 6.0]
# Floats are written by repr, which round-trips exactly, so a re-read netlist is the same network and its solve
# does the same arithmetic: differences must be exactly zero, not merely small.
SAME = 0.0

CCA = """\
project_name: cca
inlet_file: "cca_inlet.dat"
blood:
  rho: 1060.0
  mu: 4.0e-3
network:
  - label: common_carotid_artery
    sn: 1
    tn: 2
    L: 126.0e-3
    E: 700.0e3
    R0: 2.6485e-3
    h0: 0.24e-3
    gamma_profile: 2
    R1: 2.4875e8
    R2: 1.8697e9
    Cc: 1.7529e-10
"""


def branching(outlet_a: str, outlet_b: str, extra: str = "") -> str:
    """A parent and two daughters in openBF YAML with the daughters' outlet keys given."""
    return f"""\
blood: {{rho: 1050.0, mu: 0.0025}}
network:
  - {{label: parent, sn: 1, tn: 2, L: 0.1, E: 400000.0, Rp: 0.01, Rd: 0.008{extra}}}
  - {{label: a, sn: 2, tn: 3, L: 0.1, E: 800000.0, R0: 0.004, {outlet_a}}}
  - {{label: b, sn: 2, tn: 4, L: 0.12, E: 800000.0, R0: 0.004, {outlet_b}}}
"""


def write(tmp_path, name, text) -> Path:
    path = tmp_path / name
    path.write_text(text, encoding="utf-8")
    return path


def solve_document(document, source="<test>"):
    return lineanalog.solve(parse_document(document, source=source), f=F)


def assert_same_solution(a, b):
    assert np.max(np.abs(a.pressure_nodes - b.pressure_nodes)) <= SAME
    assert np.max(np.abs(a.flow_samples - b.flow_samples)) <= SAME


def round_trip(document, tmp_path, writer):
    path = tmp_path / f"round-trip-{writer.__name__}.toml"
    writer(document, path)
    return read_netlist(path)


def _render_and_write(document, path):
    path.write_text(dump_netlist(document, header="a header\nof two lines"), encoding="utf-8")


# --- openBF: the reference models -----------------------------------------------------------------------------
OPENBF_MODELS = ["boileau2015-openbf/cca.yaml", "boileau2015-openbf/uta.yaml", "boileau2015-openbf/ibif.yaml",
                 "boileau2015-openbf/adan56.yaml", "matthys2007-invitro37-openbf/invitro_model.yaml",
                 "alastruey2007-circle-of-willis-openbf/circle_of_willis.yaml",
                 "charlton2019-pwdb/openbf_baseline_subject1_config.yml"]


@pytest.mark.parametrize("model", OPENBF_MODELS)
def test_openbf_reference_models_import_and_round_trip(model, tmp_path, invariants):
    path = REFERENCE / model
    document = read_openbf(path)
    network = parse_document(document, source=str(path))
    config = yaml.safe_load(path.read_text())
    assert len(network.vessels) == len(config["network"])
    direct = lineanalog.solve(network, f=F)
    invariants(direct)
    for writer in (write_netlist, _render_and_write):  # the project's writer and the import command's
        assert_same_solution(direct, lineanalog.solve(round_trip(document, tmp_path, writer), f=F))


def test_openbf_round_trip_of_a_small_model(tmp_path):
    document = read_openbf(write(tmp_path, "cca.yaml", CCA))
    assert tomllib.loads(dump_netlist(document)) == document
    assert tomllib.loads(dump_netlist(document)) == document
    direct = solve_document(document)
    assert_same_solution(direct, lineanalog.solve(round_trip(document, tmp_path, _render_and_write), f=F))
    termination, = document["termination"]
    assert (termination["r1"], termination["r2"], termination["compliance"]) == (2.4875e8, 1.8697e9, 1.7529e-10)
    assert document["source"] == {"node": "n1", "kind": "flow", "amplitude": 1e-6}
    assert "cca_inlet.dat" in document["netlist"]["description"]


# --- openBF quirks --------------------------------------------------------------------------------------------
def test_quirk_yaml11_floats_read_as_strings_are_numbers(tmp_path):
    """PyYAML (YAML 1.1) reads 1e-13 and 1.0e8 as strings; openBF means numbers."""
    text = branching("R1: 2.67e9, R2: 1.0e8, Cc: 1e-13", "Rt: 0.0", extra=", h0: 1e-3")
    raw = yaml.safe_load(text)["network"]
    assert raw[1]["Cc"] == "1e-13" and raw[1]["R2"] == "1.0e8" and raw[0]["h0"] == "1e-3"  # the quirk is real
    document = read_openbf(write(tmp_path, "floats.yaml", text))
    a = next(t for t in document["termination"] if t["node"] == "n3")
    assert (a["r1"], a["r2"], a["compliance"]) == (2.67e9, 1.0e8, 1e-13)
    assert document["vessel"][0]["thickness"] == 1e-3
    matthys = read_openbf(REFERENCE / "matthys2007-invitro37-openbf/invitro_model.yaml")  # the real case: Cc: 1e-13
    assert all(t["compliance"] == 1e-13 for t in matthys["termination"])


@pytest.mark.parametrize("value, message", [("'abc'", "expected a number, got 'abc'"),
                                            ("'nan'", "expected a finite number"),
                                            ("true", "got a boolean"), ("[1, 2]", "got a list"),
                                            ("-3.0", "must be positive")])
def test_malformed_numbers_name_file_vessel_and_field(tmp_path, value, message):
    path = write(tmp_path, "bad.yaml", branching("Rt: 0.0", "Rt: 0.0").replace("E: 800000.0, R0: 0.004, Rt",
                                                                                 f"E: {value}, R0: 0.004, Rt", 1))
    with pytest.raises(InputFileError) as error:
        read_openbf(path)
    text = str(error.value)
    assert str(path) in text and "vessel 'a' (#2)" in text and "field 'E'" in text and message in text


def test_quirk_key_spellings_with_spaces(tmp_path):
    """Older files write 'gamma profile', 'inlet file', 'project name'; they mean the underscore keys."""
    text = branching("Rt: 0.0", "Rt: 0.0").replace("blood:", "project name: spaced\ninlet file: in.dat\nblood:")
    text = text.replace("Rd: 0.008", "Rd: 0.008, gamma profile: 9")
    document = read_openbf(write(tmp_path, "spaced.yaml", text))
    assert document["netlist"]["title"] == "spaced" and "in.dat" in document["netlist"]["description"]
    parent = document["vessel"][0]
    assert parent["losses"] == {"viscous": "womersley"}  # gamma 9 -> Womersley; the daughters (default 2) Poiseuille
    assert document["losses"]["viscous"] == "poiseuille"
    assert "losses" not in document["vessel"][1]
    forced = read_openbf(tmp_path / "spaced.yaml", viscous="none")
    assert forced["losses"]["viscous"] == "none" and all("losses" not in v for v in forced["vessel"])


def test_quirk_missing_h0_uses_the_empirical_law(tmp_path):
    """No h0: openBF computes h = R (a e^{bR} + c e^{dR}); uniform vessels get a constant, tapers a table."""
    document = read_openbf(write(tmp_path, "noh0.yaml", branching("Rt: 0.0", "Rt: 0.0")), thickness_points=7)
    a, b, c, d = EMPIRICAL_THICKNESS
    daughter = document["vessel"][1]
    assert daughter["thickness"] == pytest.approx(0.004 * (a * math.exp(b * 0.004) + c * math.exp(d * 0.004)),
                                                  rel=1e-15, abs=0)  # abs=0: h of 6.6e-4 m
    # (the same operations on both sides but math.exp here, numpy's exp there: <= 1 ulp each, 2 ε; 1e-15 = 4.5 ε)
    table = document["vessel"][0]["thickness"]
    assert table["kind"] == "table" and table["interpolation"] == "pchip" and len(table["positions"]) == 7
    radii = 0.01 + (0.008 - 0.01) * np.array(table["positions"]) / 0.1
    # the same law on radii rebuilt here (3 roundings, ×(1 + |bR| ≈ 6) through the exponent: 18 ε) + exp's ulp and 4
    # ops: 24 ε = 5.3e-15 worst, above the 1e-15 this had (measured 0: the importer builds the radii the same way)
    assert np.allclose(table["values"], empirical_thickness(radii), rtol=1e-14, atol=0)
    assert table["positions"][0] == 0.0 and table["positions"][-1] == 0.1
    assert document["vessel"][0]["wall_law"] == "thin-wall-incompressible"
    # The benchmark's CGS form of the law (b = -5.053 /cm, d = -0.1114 /cm) is the same law:
    r_cm = 0.5
    h_cm = r_cm * (0.2802 * math.exp(-5.053 * r_cm) + 0.1324 * math.exp(-0.1114 * r_cm))
    # the constants' decimal roundings (1 ε each) × |bR| = 2.5 in the small term, exp's ulp, ~6 ops, /100 and ×100:
    # ~10 ε = 2.2e-15; was rel=1e-12, too loose to fail (measured 0); 1e-14 leaves 4.5x
    assert float(empirical_thickness(r_cm / 100)) * 100 == pytest.approx(h_cm, rel=1e-14, abs=0)


def _z0(document, vessel_name):
    network = parse_document(document)
    vessel = network.vessel(vessel_name)
    return float(vessel.characteristic_impedance(vessel.length))


@pytest.mark.parametrize("mode", ["matched", "parallel", "openbf-code"])
def test_quirk_two_element_outlet(tmp_path, mode):
    """R1 and Cc without R2: R1 is the total peripheral resistance R_T (openBF manual)."""
    path = write(tmp_path, "wk2.yaml", branching("R1: 3.0e9, Cc: 1.0e-10", "Rt: 0.0"))
    document = read_openbf(path, wk2=mode)
    term = next(t for t in document["termination"] if t["node"] == "n3")
    z0 = _z0(document, "a")  # the importer's Z0 must be the netlist's own rho c / A0 at the end
    expected = {"matched": (z0, 3.0e9 - z0), "parallel": (0.0, 3.0e9), "openbf-code": (3.0e9, 3.0e9 - z0)}[mode]
    # Z0 = ρc/A0, c = √(2Eh/(3ρR)), on each side (importer, netlist): ~12 roundings each, 25 ε = 5.6e-15; r2 = R1 − Z0
    # with Z0/R1 = 0.06 adds ~3 ε; was rel=1e-13 (450 ε; measured 0.76 ε); 2e-14 leaves 3.5x
    assert term["r1"] == pytest.approx(expected[0], rel=2e-14) and term["r2"] == pytest.approx(expected[1], rel=2e-14)
    assert term["compliance"] == 1.0e-10
    if mode != "openbf-code":  # the steady terminal resistance is R_T
        # Z0 + (R1 − Z0): 2 roundings at the scale of R1, <= 1 ε = 2.2e-16; measured 0; 1e-15 leaves 4.5x
        assert term["r1"] + term["r2"] == pytest.approx(3.0e9, rel=1e-15)


def test_two_element_outlet_below_the_characteristic_impedance_is_refused(tmp_path):
    path = write(tmp_path, "low.yaml", branching("R1: 1.0e6, Cc: 1.0e-10", "Rt: 0.0"))
    with pytest.raises(InputFileError, match=r"vessel 'a' \(#2\), field 'R1'.*characteristic impedance"):
        read_openbf(path)
    assert read_openbf(path, wk2="parallel")["termination"][0]["r2"] == 1.0e6


def test_quirk_inlet_impedance_matching(tmp_path):
    """openBF replaces R1 by the vessel's Z0 at run time and keeps R1 + R2."""
    path = write(tmp_path, "match.yaml", branching("R1: 1.0e8, R2: 2.0e9, Cc: 1e-10, inlet_impedance_matching: true",
                                                   "Rt: 0.0"))
    document = read_openbf(path)
    term = next(t for t in document["termination"] if t["node"] == "n3")
    assert term["r1"] == pytest.approx(_z0(document, "a"), rel=2e-14)  # 25 ε, as above; was 1e-13; measured 0.5 ε
    assert term["r1"] + term["r2"] == pytest.approx(2.1e9, rel=1e-15)  # Z0 + (R1 + R2 − Z0): <= 1.5 ε; measured 0


@pytest.mark.parametrize("rt", [0.0, 0.5, -0.25, 1.0, -1.0])
def test_quirk_reflection_coefficient_outlet(tmp_path, rt):
    """Rt is a reflection coefficient: the imported termination reflects exactly Rt (lossless vessels)."""
    document = read_openbf(write(tmp_path, "rt.yaml", branching(f"Rt: {rt}", "Rt: 0.0")), viscous="none")
    term = next(t for t in document["termination"] if t["node"] == "n3")
    assert term["kind"] == {0.0: "matched", 1.0: "closed", -1.0: "open"}.get(rt, "resistance")
    solution = lineanalog.solve(parse_document(document), f=[2.0, 9.0], shape="exact")
    # P/Q at the end equals Z_L to the tree solve's rounding (~10 roundings per vessel, 2 vessels) + Γ's 6 + the
    # importer's Z_L (~15): ~40 ε on Z; |dΓ/d ln Z| <= 1/2: 20 ε = 4.4e-15; was atol=1e-12 (4500 ε; measured
    # <= 0.87 ε = 1.9e-16); 1e-14 leaves 2x on the worst case
    assert np.allclose(solution.in_network_reflection_coefficient("n3"), rt, rtol=0, atol=1e-14)


def test_quirk_no_outlet_data_is_openbf_default_matched(tmp_path):
    document = read_openbf(write(tmp_path, "bare.yaml", branching("E2: 1", "Rt: 0.0").replace(", E2: 1", "")))
    assert next(t for t in document["termination"] if t["node"] == "n3")["kind"] == "matched"
    assert "default Rt = 0" in document["netlist"]["description"]


def test_quirk_inlet_is_the_vessel_from_node_1_or_the_marked_one(tmp_path):
    text = branching("Rt: 0.0", "Rt: 0.0")
    assert read_openbf(write(tmp_path, "a.yaml", text))["source"]["node"] == "n1"
    renumbered = text.replace("sn: 1, tn: 2", "sn: 7, tn: 2")
    with pytest.raises(InputFileError, match="no inlet"):
        read_openbf(write(tmp_path, "b.yaml", renumbered))
    marked = renumbered.replace("label: parent,", "label: parent, inlet: P,")
    document = read_openbf(write(tmp_path, "c.yaml", marked))
    assert document["source"]["node"] == "n7" and document["source"]["kind"] == "pressure"


def test_quirk_ignored_keys_are_listed_not_dropped(tmp_path):
    text = branching("Rt: 0.0, Pout: 4426.3", "Rt: 0.0", extra=", Pext: 10000.0, M: 40, phi: 0.0, colour: red")
    description = read_openbf(write(tmp_path, "ignored.yaml", text))["netlist"]["description"]
    assert "Pext (1 vessel)" in description and "M (1 vessel)" in description
    assert "vessel 'a': Pout = 4426.3 Pa left out (openBF uses it at Windkessel outlets only)" in description
    assert "phi" not in description  # phi = 0 is the elastic wall: nothing is lost
    assert "unrecognised vessel keys, not imported: colour" in description


def test_windkessel_outlets_keep_openbf_outflow_pressure(tmp_path):
    # openBF's Pout (Pa) is the pressure a Windkessel outlet drains to: the termination's outflow_pressure
    text = branching("R1: 1.0e9, R2: 8.0e9, Cc: 1.0e-10, Pout: 4426.3", "R1: 2.0e9, R2: 9.0e9, Cc: 1.0e-10")
    document = read_openbf(write(tmp_path, "pout.yaml", text))
    outflow = {t["node"]: t.get("outflow_pressure") for t in document["termination"]}
    assert outflow == {"n3": 4426.3, "n4": None}
    network = parse_document(document)
    assert network.terminations["n3"].outflow_pressure == 4426.3 and network.terminations["n4"].outflow_pressure == 0


def test_the_pwdb_baseline_configuration_drains_every_outlet_to_33_mmhg():
    # Charlton et al. 2019: p_out = 33.2 mmHg (pwdb_model_configs.csv), written at each openBF outlet as 4426.2904 Pa
    # (the database converts with 1 mmHg = 133.322 Pa); one multiplication apart: 2 ε
    document = read_openbf(REFERENCE / "charlton2019-pwdb" / "openbf_baseline_subject1_config.yml")
    values = [t["outflow_pressure"] for t in document["termination"]]
    assert len(values) == 46 and values == pytest.approx([33.2 * 133.322] * 46, rel=2 * np.finfo(float).eps)


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("label: b,", "label: a,"), "label used twice"),
    (lambda t: t.replace("R0: 0.004, Rt", "Rt", 1), "field 'R0': missing radius"),
    (lambda t: t.replace("R0: 0.004, Rt", "R0: 0.004, Rp: 0.004, Rt", 1), "give R0 or Rp/Rd"),
    (lambda t: t.replace("sn: 2, tn: 3", "sn: 3, tn: 3"), "source and target node are both 3"),
    (lambda t: t.replace("sn: 2, tn: 3", "sn: 2.5, tn: 3"), "a node id must be an integer"),
    (lambda t: t.replace("Rt: 0.0}", "Rt: 1.5}", 1), "lies in [-1, 1]"),
    (lambda t: t.replace("Rt: 0.0}", "outlet: wk4}", 1), "'wk4' is not one of"),
    (lambda t: t.replace("blood: {rho: 1050.0, mu: 0.0025}", "blood: {mu: 0.0025}"), "blood, field 'rho': missing"),
    (lambda t: t.replace("label: parent, ", ""), "vessel #1: field 'label': missing"),
    (lambda t: "- just\n- a list\n", "expected a YAML mapping"),
    (lambda t: "network: [\n", "not valid YAML"),
])
def test_malformed_openbf_files(tmp_path, edit, message):
    path = write(tmp_path, "bad.yaml", edit(branching("Rt: 0.0", "Rt: 0.0")))
    with pytest.raises(InputFileError) as error:
        read_openbf(path)
    assert message in str(error.value) and str(path) in str(error.value)


def test_openbf_document_from_a_dict_and_its_options():
    config = yaml.safe_load(CCA)
    document = openbf_document(config, "cca.yaml", frequencies={"start": 0.0, "stop": 5.0, "count": 3})
    assert parse_document(document).frequencies.tolist() == [0.0, 2.5, 5.0]
    with pytest.raises(ValueError, match="wk2"):
        openbf_document(config, wk2="sometimes")
    with pytest.raises(InputFileError, match="file not found"):
        read_openbf("/nonexistent/model.yaml")


# --- segment lists ------------------------------------------------------------------------------------------------
TREE_CSV = """\
# a bifurcation: parent then two daughters
name,parent,length [cm],radius_proximal [mm],radius_distal [mm],thickness [mm],young_modulus [kPa],\
r1 [Pa*s/m^3],r2 [Pa*s/m^3],compliance [m^3/Pa]
aorta,,20,10,8,1.0,400,0,0,0
left,aorta,10,5,5,0.6,800,2.0e7,2.0e9,1.0e-10
right,aorta,12,5,4.5,0.6,800,2.0e7,2.5e9,1.0e-10
"""


def test_segments_round_trip(tmp_path):
    path = write(tmp_path, "tree.csv", TREE_CSV)
    document = read_segments(path, density="1050 kg/m^3", viscosity="3.5 mPa*s", viscous="womersley",
                             wall_law="moens-korteweg")
    aorta = document["vessel"][0]
    assert aorta["length"] == pytest.approx(0.2, rel=1e-15, abs=0)  # 20 cm to m: one rounding (abs=0: 0.2 m)
    assert aorta["radius"] == {"kind": "linear", "proximal": 0.01, "distal": 0.008}
    assert aorta["young_modulus"] == 4e5 and aorta["wall_law"] == "moens-korteweg"
    assert [v["proximal"] for v in document["vessel"]] == ["inlet", "aorta-end", "aorta-end"]
    assert [t["node"] for t in document["termination"]] == ["left-end", "right-end"]
    direct = solve_document(document)
    for writer in (write_netlist, _render_and_write):
        assert_same_solution(direct, lineanalog.solve(round_trip(document, tmp_path, writer), f=F))


def test_segments_equal_a_hand_written_netlist(tmp_path):
    """The CSV means exactly the netlist one would write by hand (same vessels, same solution)."""
    document = read_segments(write(tmp_path, "tree.csv", TREE_CSV), density=1050.0, wall_law="moens-korteweg")
    by_hand = lineanalog.parse_netlist("""
[netlist]
units = "SI"
[blood]
density = 1050.0
[analysis]
frequencies = [0.0, 1.0, 6.0]
[[vessel]]
name = "aorta"
proximal = "inlet"
distal = "j"
length = "20 cm"
radius = { kind = "linear", proximal = "10 mm", distal = "8 mm" }
young_modulus = "400 kPa"
thickness = "1.0 mm"
wall_law = "moens-korteweg"
[[vessel]]
name = "left"
proximal = "j"
distal = "l"
length = "10 cm"
radius = "5 mm"
young_modulus = "800 kPa"
thickness = "0.6 mm"
wall_law = "moens-korteweg"
[[vessel]]
name = "right"
proximal = "j"
distal = "r"
length = "12 cm"
radius = { kind = "linear", proximal = "5 mm", distal = "4.5 mm" }
young_modulus = "800 kPa"
thickness = "0.6 mm"
wall_law = "moens-korteweg"
[[termination]]
node = "l"
kind = "windkessel"
r1 = 2.0e7
r2 = 2.0e9
compliance = 1.0e-10
[[termination]]
node = "r"
kind = "windkessel"
r1 = 2.0e7
r2 = 2.5e9
compliance = 1.0e-10
[source]
node = "inlet"
kind = "flow"
amplitude = "1 ml/s"
""")
    a, b = solve_document(document), lineanalog.solve(by_hand, f=F)
    assert np.max(np.abs(a.input_impedance() / b.input_impedance() - 1)) < 1e-14  # unit conversions, rounding


@pytest.mark.parametrize("header, expected", [
    ("length [cm]", ("length", "cm")), ("Length (mm)", ("length", "mm")), ("length_m", ("length", "m")),
    ("wk3_R1_Pa_s_per_m3", ("r1", "Pa*s/m^3")), ("wk3_C_m3_per_Pa", ("compliance", "m^3/Pa")),
    ("E_MPa", ("young_modulus", "MPa")), ("radius_in_m", ("radius_proximal", "m")),
    ("rho_kg_per_m3", ("density", "kg/m^3")), ("Inlet Radius [m]", ("radius_proximal", "m")),
    ("wall thickness [cm]", ("thickness", "cm")), ("Outlet node", ("distal", None)), ("Name", ("name", None)),
    ("Length Source", (None, None)), ("compliance [ml/mmHg]", ("compliance", "ml/mmHg")),
])
def test_quirk_unit_spellings_in_headers(header, expected):
    """Units in brackets, parentheses, or as a suffix with _per_ for '/' and a trailing digit for a power."""
    assert parse_header(header) == expected


@pytest.mark.parametrize("header, message", [
    ("length", "column 'length': no unit; write the unit in the header, e.g. 'length [m]' or 'length_m'"),
    ("length [furlong]", "unknown unit 'furlong'"),
    ("length [Pa]", "'Pa' is a unit for a pressure"),
    ("name [m]", "name is text and takes no unit"),
])
def test_quirk_header_units_are_required_and_checked(tmp_path, header, message):
    text = TREE_CSV.replace("length [cm]", header) if not header.startswith("name") else \
        TREE_CSV.replace("name,", f"{header},")
    with pytest.raises(InputFileError) as error:
        read_segments(write(tmp_path, "units.csv", text), density=1050, wall_law="moens-korteweg")
    assert message in str(error.value) and "line 2" in str(error.value)


def test_quirk_delimiters_bom_comments_and_blanks(tmp_path):
    """Semicolons or tabs instead of commas, a UTF-8 byte-order mark, blanks around cells, comments and blank
    lines: the same table."""
    reference = solve_document(segments_document(TREE_CSV, density=1050, wall_law="moens-korteweg"))
    for delimiter in (";", "\t"):
        text = "\ufeff" + TREE_CSV.replace(",", f" {delimiter} ").replace("aorta ;", "aorta;") + "\n# end\n\n"
        path = tmp_path / "variant.csv"
        path.write_text(text, encoding="utf-8")
        document = read_segments(path, density=1050, wall_law="moens-korteweg")
        assert_same_solution(reference, solve_document(document))


def test_quirk_zero_terminal_cells_mean_not_given(tmp_path):
    """Tables write 0 in the terminal columns of segments that are not terminal (the aorta row above); a terminal
    with all zeros has no termination, and that is an error naming the row unless a default is given."""
    text = TREE_CSV.replace("2.0e7,2.5e9,1.0e-10", "0,0,0")
    path = write(tmp_path, "zeros.csv", text)
    with pytest.raises(InputFileError) as error:
        read_segments(path, density=1050, wall_law="moens-korteweg")
    assert "row 5 (vessel 'right'), column 'termination'" in str(error.value)
    document = read_segments(path, density=1050, wall_law="moens-korteweg", termination="matched")
    assert document["termination"][1] == {"node": "right-end", "kind": "matched"}


def test_quirk_total_resistance_with_compliance_is_a_matched_windkessel(tmp_path):
    text = ("name,parent,length_m,radius_m,wave_speed_m_per_s,peripheral_r [Pa*s/m^3],peripheral_c [m^3/Pa]\n"
            "root,0,0.1,0.01,5.0,0,0\nleaf,root,0.1,0.005,6.0,3e9,1e-10\n")
    document = read_segments(write(tmp_path, "rt.csv", text), density=1000)
    term, = document["termination"]
    z0 = 1000 * 6.0 / (math.pi * 0.005**2)
    # 4 roundings each side in a different order (π R R vs π R²): 8 ε = 1.8e-15 worst, above the 1e-15 this had
    # (measured 1 ε); 4e-15 leaves 2x
    assert term["kind"] == "windkessel" and term["r1"] == pytest.approx(z0, rel=4e-15)
    # Z0 + (R_T − Z0): 2 roundings at the scale of R_T, <= 1 ε; measured 0; 1e-15 leaves 4.5x
    assert term["r1"] + term["r2"] == pytest.approx(3e9, rel=1e-15) and term["compliance"] == 1e-10


def test_segments_with_node_columns_allow_loops(tmp_path):
    text = ("id,from_node,to_node,length [cm],radius [cm],wave_speed [m/s],resistance [dyn*s/cm^5]\n"
            "1,in,j,10,0.5,5,\n2,j,k,8,0.3,6,\n3,j,k,9,0.3,6,\n4,k,out,5,0.4,6,2000\n")
    document = read_segments(write(tmp_path, "loop.csv", text), density="1.05 g/cm^3", viscosity="4 cP",
                             viscous="poiseuille")
    network = parse_document(document)
    assert network.loops() and network.source.node == "in"
    # dyn s/cm^5 -> Pa s/m^3 is ×1e5, 1-2 roundings (measured exact); was approx's default rel=1e-6; 1e-15 = 4.5 ε
    assert document["termination"] == [{"node": "out", "kind": "resistance",
                                        "resistance": pytest.approx(2000e5, rel=1e-15, abs=0)}]
    solution = lineanalog.solve(network, f=F)
    assert solution.solver == "loops"


@pytest.mark.parametrize("edit, message", [
    (lambda t: t.replace("left,aorta", "left,nothing"), "row 4 (vessel 'left'), column 'parent': no segment has id "
                                                       "'nothing'"),
    (lambda t: t.replace("aorta,,20", "aorta,right,20"), "exactly one root segment"),
    (lambda t: t.replace("left,aorta,10", "left,aorta,ten"), "row 4 (vessel 'left'), column 'length [cm]': expected "
                                                            "a number, got 'ten'"),
    (lambda t: t.replace("left,aorta,10", "left,aorta,-10"), "must be positive, got -10"),
    (lambda t: t.replace("right,aorta", "left,aorta"), "vessel name 'left' used twice (also row 4)"),
    (lambda t: t.replace(",5,4.5,", ",5,,"), "column 'radius_distal [mm]': empty; a taper needs both"),
    (lambda t: t.replace("2.0e7,2.5e9,1.0e-10", "-2.0e7,2.5e9,1.0e-10"), "must not be negative"),
    (lambda t: t.replace("aorta,,20,10,8,1.0,400,0,0,0", "aorta,,20,10,8,1.0,400,0,0,0,9"), "row 3: 11 cells but the "
                                                                                            "header has 10 columns"),
    (lambda t: t.split("\n")[1] + "\n", "has no rows below it"),
])
def test_malformed_segment_lists_name_row_and_column(tmp_path, edit, message):
    path = write(tmp_path, "bad.csv", edit(TREE_CSV))
    with pytest.raises(InputFileError) as error:
        read_segments(path, density=1050, wall_law="moens-korteweg")
    assert message in str(error.value) and str(path) in str(error.value)


def test_segments_need_a_wall_law_and_blood(tmp_path):
    path = write(tmp_path, "tree.csv", TREE_CSV)
    with pytest.raises(InputFileError, match="need a wall law"):
        read_segments(path, density=1050)
    with pytest.raises(InputFileError, match="no blood density"):
        read_segments(path, wall_law="moens-korteweg")
    with pytest.raises(InputFileError, match="needs a positive blood viscosity"):
        read_segments(path, density=1050, wall_law="moens-korteweg", viscous="poiseuille")
    with pytest.raises(InputFileError, match="file not found"):
        read_segments(tmp_path / "absent.csv")


def test_segments_cycle_of_parents_is_refused(tmp_path):
    text = TREE_CSV.replace("left,aorta", "left,right").replace("right,aorta", "right,left")
    with pytest.raises(InputFileError, match="loops back on itself"):
        read_segments(write(tmp_path, "cycle.csv", text), density=1050, wall_law="moens-korteweg")


def test_segments_read_a_published_table():
    """The full-aorta table of the reference data (suffix units, 'vessel'/'parent' ids, 0 = root and 0 in the
    terminal columns of non-terminal rows) imports as it stands, given the wall law and the blood."""
    path = comparison.reference_folder() / "full_aorta_parameters.csv"
    document = read_segments(path, density="1060 kg/m^3", wall_law="thin-wall-incompressible")
    network = parse_document(document)
    assert len(network.vessels) == 20 and len(network.terminations) == 10
    assert next(v for v in document["vessel"] if v["name"] == "19")["description"].endswith(
        "right common iliac (riliac_outlet_19)")
    solution = lineanalog.solve(network, f=[0.0])
    total = 1.0 / sum(1.0 / (t["r1"] + t["r2"]) for t in document["termination"])
    assert solution.input_impedance()[0].real == pytest.approx(total, rel=1e-12)  # inviscid: just the terminals


# --- the command ---------------------------------------------------------------------------------------------------
def test_import_command_writes_a_checked_netlist(tmp_path, capsys):
    source = write(tmp_path, "cca.yaml", CCA)
    output = tmp_path / "out" / "cca.toml"
    assert main(["import", str(source), "-o", str(output)]) == 0
    assert "1 vessels, 1 terminals" in capsys.readouterr().out
    text = output.read_text()
    assert text.startswith("# Imported by `lineanalog import` from cca.yaml")
    assert_same_solution(solve_document(read_openbf(source)), lineanalog.solve(read_netlist(output), f=F))
    assert main(["run", str(output), "-o", str(tmp_path / "run"), "--no-plots"]) == 0  # the file is usable as is


def test_import_command_refuses_to_overwrite_and_leaves_no_partial_files(tmp_path, capsys):
    source = write(tmp_path, "cca.yaml", CCA)
    output = tmp_path / "cca.toml"
    output.write_text("my edits")
    assert main(["import", str(source), "-o", str(output)]) == 1
    assert "exists; pass --force" in capsys.readouterr().err and output.read_text() == "my edits"
    assert main(["import", str(source), "-o", str(output), "--force"]) == 0
    assert output.read_text() != "my edits"
    bad = write(tmp_path, "bad.yaml", CCA.replace("E: 700.0e3", "E: seven"))
    before = sorted(os.listdir(tmp_path))
    assert main(["import", str(bad), "-o", str(tmp_path / "bad.toml")]) == 1
    err = capsys.readouterr().err
    assert "vessel 'common_carotid_artery' (#1), field 'E'" in err and "Traceback" not in err
    assert sorted(os.listdir(tmp_path)) == before  # nothing written, no temporary file left behind


def test_import_command_segments_and_format_detection(tmp_path, capsys):
    source = write(tmp_path, "tree.dat", TREE_CSV)
    output = tmp_path / "tree.toml"
    assert main(["import", str(source), "-o", str(output)]) == 1
    assert "cannot tell the format" in capsys.readouterr().err
    assert main(["import", str(source), "-o", str(output), "--format", "segments", "--density", "1050 kg/m^3",
                 "--wall-law", "moens-korteweg", "--title", "my tree"]) == 0
    network = read_netlist(output)
    assert network.title == "my tree" and len(network.vessels) == 3
