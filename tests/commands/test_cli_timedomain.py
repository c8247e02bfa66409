"""``lineanalog step`` and ``lineanalog pulse``: tables against theory, plots, errors without tracebacks, and no
partial output."""

from __future__ import annotations

import csv
import subprocess
import sys

import numpy as np
import pytest

import lineanalog
from lineanalog.cli import main


def _rows(path):
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def test_step_table_matches_the_ray_theory(tmp_path, capsys):
    """A matched pressure step into the trifurcation: every site's first front against eqs. 4–6 and ∫ds/c."""
    out = tmp_path / "step"
    assert main(["step", "trifurcation", "--matched-source", "--cells", "40", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "first fronts" in printed and "behind its characteristic impedance" in printed
    assert sorted(p.name for p in out.iterdir()) == ["fronts.csv", "step_pressure.csv", "step_pressure.png",
                                                     "wave_diagram.png"]
    rows = _rows(out / "fronts.csv")
    assert {r["site"] for r in rows} >= {"root", "junction", "first-end", "second-end", "third-end"}
    network = lineanalog.examples.load("trifurcation")
    y = [float(v.characteristic_admittance(0.0)) for v in network.vessels]
    gamma = (y[0] - sum(y[1:])) / (y[0] + sum(y[1:]))
    for r in rows:
        theory = float(r["amplitude_theory_dyn_per_cm2"])
        # 2 %: the default reading (ten rise times) at 40 cells per vessel, a fixed bias of ≈ 1 %
        assert float(r["amplitude_dyn_per_cm2"]) == pytest.approx(theory, rel=2e-2)
        assert abs(float(r["arrival_s"]) - float(r["arrival_theory_s"])) < 2e-4  # 0.2 ms: 1 % of 20 ms
        if r["vessel"] != "parent" or r["site"] == "junction":
            assert theory == pytest.approx(350.0 * (1 + gamma), rel=1e-4)  # 5 significant digits in the CSV
    steps = np.loadtxt(out / "step_pressure.csv", delimiter=",", skiprows=1)
    assert steps.shape[1] == len(rows) + 1 and np.all(np.diff(steps[:, 0]) > 0)


def test_step_default_resolution_reads_every_site(tmp_path, capsys):
    """The bifurcation's own (frequency-domain) cells are too coarse for fronts; by default the step gives the
    vessel of shortest transit 40 cells and the others in proportion, and every site's front is then read
    within 3 % of the ray theory (flow source: Γ = +1 at the root; Windkessel ends pass the front's edge)."""
    out = tmp_path / "bif"
    assert main(["step", "bifurcation", "-o", str(out), "--no-plots"]) == 0
    printed = capsys.readouterr().out
    assert "no front read" not in printed and "*" not in printed.split("first fronts")[1]
    rows = _rows(out / "fronts.csv")
    assert len(rows) == 7
    network = lineanalog.examples.load("bifurcation")
    for r in rows:
        # 3 %: the quiet time before the Windkessel's slow reflection is ~6 rise times of the daughters' fronts
        assert float(r["amplitude_dyn_per_cm2"]) == pytest.approx(float(r["amplitude_theory_dyn_per_cm2"]), rel=3e-2)
        assert abs(float(r["arrival_s"]) - float(r["arrival_theory_s"])) < 1e-4  # 0.1 ms of 10-30 ms
    from lineanalog.commands.step import with_overrides

    cells = [v.discretisation["cells"] for v in with_overrides(network, resolution=40).vessels]
    assert cells == [115, 40, 40]  # 21.4 ms against 7.5 ms of transit: ceil(40 × 2.857)


def test_step_with_the_netlists_flow_source(tmp_path, capsys):
    """The bundled uniform tube with an open end: a flow step; the front doubles nowhere, vanishes at the open
    end (no front read there), and the wave diagram is drawn along the tube."""
    out = tmp_path / "open"
    assert main(["step", "uniform-open", "--cells", "40", "-o", str(out), "--units", "SI"]) == 0
    printed = capsys.readouterr().out
    assert "flow step of 1e-06 m^3/s" in printed and "[no front] no reading at 1 site(s) (out)" in printed
    rows = _rows(out / "fronts.csv")
    z0 = float(lineanalog.examples.load("uniform-open").vessels[0].characteristic_impedance(0.0))
    unread = [r for r in rows if r["status"] != "ok"]  # the open end is in the table, flagged, with no number
    assert [(r["site"], r["status"], r["amplitude_Pa"]) for r in unread] == [("out", "no front", "")]
    for r in rows:
        if r["status"] != "ok":
            continue
        # the CSV's 6 significant digits (:.6g): half a unit of the sixth, at most 5e-6 (1e-5 had been set)
        assert float(r["amplitude_theory_Pa"]) == pytest.approx(z0 * 1e-6, rel=5e-6)
        assert float(r["amplitude_Pa"]) == pytest.approx(z0 * 1e-6, rel=2e-2)  # 2 %: 40 cells, default reading


def test_pulse_tables_and_plots(tmp_path, capsys):
    """The bundled inflow through the bifurcation (lossless vessels, Windkessel ends): the mean pressure is the
    same at every site and equals the mean flow times the parallel R1 + R2 of the two ends (by hand)."""
    out = tmp_path / "pulse"
    assert main(["pulse", "bifurcation", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "systolic" in printed and "aortic_inflow.csv" in printed
    assert sorted(p.name for p in out.iterdir()) == ["indices.csv", "path_waveforms.csv", "pressure_summary.csv",
                                                     "pulse_along_path.png", "terminal_waveforms.png",
                                                     "wave_diagram.png", "waveforms.csv"]
    rows = _rows(out / "pressure_summary.csv")
    mean_flow = 103.085e-6  # m^3/s, the bundled inflow's mean
    expected = mean_flow * (1671 + 15000) * 1e5 / 2 / 133.322387415  # mmHg
    for r in rows:
        assert float(r["mean_mmHg"]) == pytest.approx(expected, rel=1e-5)  # 6 significant digits in the CSV
        # three %.6g values below 1000 mmHg (3 decimals): <= 5e-4 each, 1.5e-3 summed; 2e-3 leaves 1.3x
        assert float(r["pulse_mmHg"]) == pytest.approx(float(r["systolic_mmHg"]) - float(r["diastolic_mmHg"]),
                                                       abs=2e-3)
    ends = {r["site"]: float(r["pulse_mmHg"]) for r in rows}
    assert ends["left-end"] > ends["root"]  # the pulse grows towards the periphery here
    waves = np.loadtxt(out / "waveforms.csv", delimiter=",", skiprows=1)
    assert waves.shape == (201, 7)


def test_pulse_by_transient_agrees_with_the_synthesis(tmp_path):
    a, b = tmp_path / "synthesis", tmp_path / "transient"
    assert main(["pulse", "bifurcation", "--harmonics", "10", "--no-plots", "-o", str(a)]) == 0
    assert main(["pulse", "bifurcation", "--harmonics", "10", "--no-plots", "--method", "transient", "-o", str(b)]) == 0
    p, q = (np.loadtxt(d / "waveforms.csv", delimiter=",", skiprows=1) for d in (a, b))
    # 1e-3 of each column's swing: the trapezoidal rule's frequency warping at the default step (see
    # tests/test_periodic.py) and the 1e-6 periodicity tolerance
    assert np.max(np.abs(p - q) / np.ptp(p, axis=0)) < 1e-3


@pytest.mark.parametrize("content, pieces", [
    ("t [s],Q [ml/s]\n0,1\n0.5,2\n0.4,3\n", ["line 4", "increase strictly"]),
    ("t [s],Q [ml/s]\n0,1\n", ["line 2", "only one data line"]),
    ("t [s],Q [ml/s]\n0,1\n0.5,nan\n1,1\n", ["line 3", "'nan'"]),
    ("t [s],Q [ml/s],P [mmHg]\n0,1,2\n1,1,2\n", ["line 1", "3 columns"]),
])
def test_pulse_with_a_bad_inflow_file(tmp_path, capsys, content, pieces):
    inflow = tmp_path / "inflow.csv"
    inflow.write_text(content)
    out = tmp_path / "out"
    assert main(["pulse", "bifurcation", "--inflow", str(inflow), "-o", str(out)]) == 1
    error = capsys.readouterr().err
    assert str(inflow) in error
    for piece in pieces:
        assert piece in error
    assert not out.exists() or list(out.iterdir()) == []


def test_errors_exit_1_without_a_traceback(tmp_path):
    """Through the real entry point: a bad inflow names its file and line; nothing is written."""
    inflow = tmp_path / "bad.csv"
    inflow.write_text("t [s],Q [ml/s]\n0,1\n")
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "lineanalog", "pulse", "bifurcation", "--inflow", str(inflow),
                             "-o", str(out)], capture_output=True, text=True, timeout=120)
    assert result.returncode == 1 and "Traceback" not in result.stderr
    assert "bad.csv: line 2: only one data line" in result.stderr
    assert not out.exists() or list(out.iterdir()) == []


def test_step_refuses_exact_cells_and_accepts_an_override(tmp_path, capsys):
    text = lineanalog.examples.path("uniform-matched").read_text().replace('shape = "T"', 'shape = "exact"')
    path = tmp_path / "exact.toml"
    path.write_text(text)
    assert main(["step", str(path), "-o", str(tmp_path / "a"), "--no-plots"]) == 1
    assert "exact cells" in capsys.readouterr().err and not (tmp_path / "a").exists()
    assert main(["step", str(path), "--shape", "pi", "-o", str(tmp_path / "b"), "--no-plots"]) == 0
    assert main(["step", str(path), "--shape", "pi", "--path", "nowhere", "-o", str(tmp_path / "c")]) == 1
    assert "'nowhere' is not a terminal" in capsys.readouterr().err
