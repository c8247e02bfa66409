"""The bundled 55-artery tree `stergiopulos1992-55` against its sources (not against its own output).

Sources (copies in data/stergiopulos1992-55-pylsewave/, see its PROVENANCE.md):

* the segment table (pylsewave's transcription of Stergiopulos et al. 1992, Table 1): lengths, radii, thickness;
* the segment compliances of Table 1 and the terminal loads of Table 2 as transcribed in the public MATLAB file
  parameters_stergiopulos.m (sgrillenzoni/MCL_model): stergiopulos1992_table1_compliances.csv (ml/mmHg) and
  stergiopulos1992_terminals.csv (SI).

What must hold: two-element terminal loads (a Windkessel with r1 = 0) carrying the table's R_T and C_T; every
segment's compliance ∫ C′ ds equal to Table 1's; the total peripheral resistance of the table (1.007 mmHg·s/ml) and
the network's steady input resistance within the bound its vessels' steady resistances allow; the total compliance.
"""

from __future__ import annotations

import csv
import math
import tomllib
from decimal import Decimal
from pathlib import Path

import numpy as np
import pytest

import lineanalog
from conftest import REFERENCE_DATA
from lineanalog import examples
from lineanalog.circuit.cells import build_circuit
from lineanalog.model.units import to_si

EPS = np.finfo(float).eps
NAME = "stergiopulos1992-55"
FOLDER = REFERENCE_DATA / "stergiopulos1992-55-pylsewave"


def rows(name):
    return list(csv.DictReader(Path(FOLDER / name).read_text(encoding="utf-8").splitlines()))


@pytest.fixture(scope="module")
def network():
    return examples.load(NAME)


@pytest.fixture(scope="module")
def document():
    return tomllib.loads(examples.path(NAME).read_text())


def segments():
    return {int(r["id"]): r for r in rows("stergiopulos1992_55_segments.csv")}


def terminal_loads():
    return {int(r["segment"]): r for r in rows("stergiopulos1992_terminals.csv")}


def table1():
    """Table 1's compliance of every segment, SI (m³/Pa), from the ml/mmHg of the transcription."""
    return {int(r["segment"]): to_si(f"{r['C_ml_per_mmHg']} ml/mmHg", "compliance")
            for r in rows("stergiopulos1992_table1_compliances.csv")}


def vessel_of(network, k):
    """Segment k: the vessel ending at node d<k> (the netlist names its nodes so)."""
    (vessel,) = [v for v in network.vessels if v.distal == f"d{k}"]
    return vessel


def test_geometry_and_wall_thickness_are_table_1s(network, document):
    table = segments()
    assert len(table) == len(network.vessels) == 55
    specs = {v["name"]: v for v in document["vessel"]}
    for k, row in table.items():
        vessel = vessel_of(network, k)
        assert vessel.name == row["name"]
        assert vessel.length == to_si(float(row["length_cm"]), "length", "CGS")
        for s, column in ((0.0, "radius_proximal_cm"), (vessel.length, "radius_distal_cm")):
            # A0 = pi r^2 and back: two roundings and a square root, 1e-15 relative at most
            assert math.sqrt(float(vessel.area(s)) / math.pi) == pytest.approx(float(row[column]) * 1e-2, rel=4 * EPS)
        spec = specs[vessel.name]
        assert spec["thickness"] == float(row["wall_thickness_cm"])
        assert spec["wall_law"] == "thin-wall-incompressible"


def test_terminal_loads_are_table_2s_two_element_loads(network):
    """Every end of the tree is closed by R_T to the outflow pressure and C_T to the reference: a Windkessel with
    r1 = 0 (lineanalog.model.boundary.Windkessel), r2 = R_T and C = C_T, the table's numbers exactly (they are
    written in SI, the unit factor is 1, so parsing is the only rounding and it is exact)."""
    loads = terminal_loads()
    assert len(loads) == len(network.terminations) == 28
    leaves = {v.distal for v in network.vessels} - {v.proximal for v in network.vessels}
    assert {f"d{k}" for k in loads} == leaves == set(network.terminations)
    for k, load in loads.items():
        termination = network.terminations[f"d{k}"]
        assert termination.kind == "windkessel"
        assert termination.r1 == 0.0
        assert termination.r2 == float(load["R_T_Pa_s_per_m3"])
        assert termination.compliance == float(load["C_T_m3_per_Pa"])
        assert termination.outflow_pressure == 0.0  # no venous pressure in the sources (README)


def _half_unit_of_last_digit(text: str) -> float:
    """Half a unit in the last printed digit of ``text``, relative to its value: its rounding error."""
    exponent = Decimal(text).as_tuple().exponent
    return 0.5 * 10.0**exponent / abs(float(text))


def test_every_bed_has_the_time_constant_0186_s():
    """R_T C_T = 0.186 s for every bed (the MATLAB file's note; Stergiopulos chose C_T proportional to 1/R_T), to
    the rounding of the printed R_T and C_T: half a unit of each last digit, relative, summed."""
    for load in terminal_loads().values():
        r, c = load["R_T_Pa_s_per_m3"], load["C_T_m3_per_Pa"]
        bound = _half_unit_of_last_digit(r) + _half_unit_of_last_digit(c) + _half_unit_of_last_digit("0.1860")
        assert abs(float(r) * float(c) / 0.186 - 1) <= bound, load["terminal"]


def test_22_beds_equal_the_starfish_values():
    """The PROVENANCE's cross-check: 22 of the 28 beds have R_T = STARFiSh vascularNetwork55_Mod's Rc / 0.8 and
    C_T = its C to the four figures of the MATLAB transcription (half a unit of the fourth figure: 5e-4 of the
    smallest mantissa 1, relative); the 6 others are the ones the STARFiSh file has wrong or lacks."""
    starfish = {r["name"]: r for r in csv.DictReader(
        (REFERENCE_DATA / "starfish-networks/vascularNetwork55_Mod_terminals.csv").read_text().splitlines())}
    names = {"R.Vertebral": 6, "R.Radial": 8, "R.Interosseous": 10, "R.Ulnar II": 11, "R.Internal Carotid": 12,
             "R.External Carotid": 13, "L.Internal Carotid": 16, "L.External Carotid": 17, "L.Vertebral": 20,
             "L.Radial": 22, "L.Interosseous": 24, "L.Ulnar II": 25, "Splentic": 33, "Superior Mesenteric": 34,
             "L.Internal Iliac": 45, "l.Deep Femoral": 47, "L.Posterior Tibial": 48, "L.Anterior Tibial": 49,
             "R.Internal Iliac": 51, "R.Deep Femoral": 53, "R.Posterior Tibial": 54, "R.Anterior Tibial": 55}
    loads = terminal_loads()
    for name, k in names.items():
        assert loads[k]["status"].startswith("equals")
        rc, c = float(starfish[name]["wk3_Rc_Pa_s_per_m3"]), float(starfish[name]["wk3_C_m3_per_Pa"])
        assert float(loads[k]["R_T_Pa_s_per_m3"]) == pytest.approx(rc / 0.8, rel=5e-4)  # 4 figures (docstring)
        # abs=0: a compliance of 3e-11 m³/Pa is below approx's default abs=1e-12 by only 30 times (3 % relative)
        assert float(loads[k]["C_T_m3_per_Pa"]) == pytest.approx(c, rel=5e-4, abs=0)
    assert sorted(k for k, load in loads.items() if load["status"].startswith("differs")) == [26, 31, 32, 36, 38, 40]


def _rounding_bound(cells: int) -> float:
    """Relative error of a segment's compliance: rounding only.

    C′ = dA/dP = 1/E with E = 2 E_w h / (3 r A) (thin wall, A = pi r^2), so C′(s) = 3 pi r(s)^3 / (2 E_w h): a cubic
    in s on a linear taper, which the 10-point Gauss-Legendre rule of lineanalog.model.profiles integrates exactly
    (it is exact to degree 19) — no quadrature error.  What remains is rounding: about 12 operations per node
    (the taper, pi r^2, sqrt(A/pi), E, 1/E), 10 weighted positive terms and the half-interval sum, 25 eps; the
    generator's E_w (10 operations) and the ml/mmHg conversion (2); then one rounding per cell summed.  64 eps per
    segment plus one per cell."""
    return (64 + cells) * EPS


def test_segment_compliances_are_table_1s(network, document):
    """∫ C′ ds over every segment equals Table 1's compliance: lineanalog's own integral (Vessel.compliance), the
    circuit's cell compliances summed per vessel, and the closed form 3 pi l (r_p + r_d)(r_p^2 + r_d^2) / (8 E_w h)
    of a linear taper evaluated here from the netlist's E_w."""
    c_table = table1()
    specs = {v["name"]: v for v in document["vessel"]}
    circuit = build_circuit(network, 20.0, warn_cutoff=False)
    per_vessel = np.bincount(circuit.cell_vessel, weights=circuit.cell_compliance, minlength=len(network.vessels))
    cells = np.bincount(circuit.cell_vessel, minlength=len(network.vessels))
    index = {v.name: i for i, v in enumerate(network.vessels)}
    for k, row in segments().items():
        vessel = vessel_of(network, k)
        i = index[vessel.name]
        expected = c_table[k]
        young = to_si(specs[vessel.name]["young_modulus"], "young_modulus")
        length, rp, rd, h = (to_si(float(row[c]), "length", "CGS") for c in
                             ("length_cm", "radius_proximal_cm", "radius_distal_cm", "wall_thickness_cm"))
        closed_form = 3 * math.pi * length * (rp + rd) * (rp * rp + rd * rd) / (8 * young * h)
        bound = _rounding_bound(int(cells[i]))
        for value in (float(vessel.compliance()[0]), float(per_vessel[i]), closed_form):
            assert abs(value / expected - 1) <= bound, (vessel.name, value, expected)


def test_total_compliance_is_the_tables_sum(network):
    """Vessels ∑ C_seg = Table 1's sum (0.834 ml/mmHg), terminals ∑ C_T (0.185 ml/mmHg), in all 1.019 ml/mmHg."""
    c_table = table1()
    c_terminals = sum(float(r["C_T_m3_per_Pa"]) for r in terminal_loads().values())
    vessels = sum(float(v.compliance()[0]) for v in network.vessels)
    circuit = build_circuit(network, 20.0, warn_cutoff=False)
    assert abs(vessels / sum(c_table.values()) - 1) <= _rounding_bound(circuit.n_cells)
    assert abs(network.total_compliance() / (sum(c_table.values()) + c_terminals) - 1) <= _rounding_bound(
        circuit.n_cells)
    ml_per_mmhg = to_si("1 ml/mmHg", "compliance")
    assert round(sum(c_table.values()) / ml_per_mmhg, 3) == 0.834
    assert round(c_terminals / ml_per_mmhg, 3) == 0.185
    assert round(network.total_compliance() / ml_per_mmhg, 3) == 1.019


def _poiseuille(row, viscosity):
    """8 mu / pi ∫ ds / r^4 over a linear taper: 8 mu l (r_p^2 + r_p r_d + r_d^2) / (3 pi r_p^3 r_d^3)."""
    length, rp, rd = (to_si(float(row[c]), "length", "CGS") for c in
                      ("length_cm", "radius_proximal_cm", "radius_distal_cm"))
    return 8 * viscosity * length * (rp * rp + rp * rd + rd * rd) / (3 * math.pi * rp**3 * rd**3)


def test_steady_input_resistance_against_the_tables_peripheral_resistance(network):
    """The parallel sum of Table 2's R_T is 1.007 mmHg·s/ml (the figure the MATLAB file's check prints).  The
    network's steady input resistance exceeds it by what its vessels' steady resistances (Poiseuille's, which is
    Womersley's at 0 Hz) add:

    * exactly: Z_in(0) equals the series-parallel reduction of the closed-form Poiseuille resistances and the R_T
      computed here, to rounding (a positive series-parallel network: every operation a sum, product or reciprocal
      of positive numbers, one rounding each, adding without cancellation; 8 per cell of the circuit bounds both
      the solver's chain and the reduction's);
    * bounded from the tables alone: with root pressure p = Q Z_in(0), terminal pressures p_k = q_k R_T,k <= p and
      path drops d_k = p − p_k >= 0, each segment s carries Q_s = ∑_{k below s} q_k <= p G_s (G_s = ∑ 1/R_T,k
      below s), so d_k <= p ∑_{s on the path to k} R_s G_s; from Q = ∑ q_k, Z_in(0) = TPR (1 + ∑ d_k / (Q R_T,k))
      <= TPR + Z_in(0) beta with beta = TPR ∑_s R_s G_s², hence 0 <= Z_in(0) − TPR <= TPR beta / (1 − beta)."""
    loads = terminal_loads()
    table = segments()
    r_t = {k: float(load["R_T_Pa_s_per_m3"]) for k, load in loads.items()}
    tpr = 1.0 / sum(1.0 / r for r in r_t.values())
    assert round(tpr / to_si("1 mmHg*s/ml", "resistance"), 3) == 1.007

    viscosity = network.vessels[0].viscosity
    resistance = {k: _poiseuille(row, viscosity) for k, row in table.items()}
    children = {k: [c for c in table if vessel_of(network, c).proximal == f"d{k}"] for k in table}

    def load_at(k):  # the resistance seen downstream of segment k's distal end
        return r_t[k] if not children[k] else 1.0 / sum(1.0 / (resistance[c] + load_at(c)) for c in children[k])

    def conductance_below(k):  # G_k: the terminal conductances below segment k
        return 1.0 / r_t[k] if not children[k] else sum(conductance_below(c) for c in children[k])

    reduced = resistance[1] + load_at(1)
    solution = lineanalog.solve(network, f=[0.0])
    z0 = solution.input_impedance()[0]
    assert z0.imag == 0.0
    assert abs(z0.real / reduced - 1) <= 8 * solution.circuit.n_cells * EPS

    beta = tpr * sum(resistance[k] * conductance_below(k) ** 2 for k in table)
    assert beta < 1
    assert 0.0 <= z0.real - tpr <= tpr * beta / (1 - beta)
