"""``lineanalog pulse``: the netlist's own inflow by default, ``--inflow`` over it, the generic one otherwise, and
rescaling by ``--stroke-volume``, ``--heart-rate`` and ``--cardiac-output``."""

from __future__ import annotations

import csv
import subprocess
import sys

import numpy as np
import pytest

from lineanalog.cli import main
from lineanalog.examples import path as bundled
from lineanalog.io.waveforms import bundled_inflow_path, read_inflow
from lineanalog.time.inflow import inflow_summary

MMHG = 133.322387415
# The bifurcation: inviscid vessels, two Windkessel ends of R1 + R2 = 1671 + 15000 dyn*s/cm^5: the mean pressure is
# the mean flow times their parallel resistance, everywhere (tests/commands/test_cli_timedomain.py).
BIFURCATION_R = (1671 + 15000) * 1e5 / 2  # Pa*s/m^3
# The bounds below are the CSV's printed digits (lineanalog/commands/pulse.py): pressure_summary.csv has 6 significant
# digits (%.6g: <= 5e-6 relative, so rel=1e-5 leaves 2x), waveforms.csv's time 6 decimals (%.6f: <= 5e-7 s, so
# abs=1e-6 leaves 2x); the values themselves are exact to rounding (the mean is the DC term of a linear network).


def _root(folder):
    with open(folder / "pressure_summary.csv", newline="") as handle:
        return next(csv.DictReader(handle))


def _mean_flow(row) -> float:
    """The root's mean flow in m^3/s from the column in the netlist's units."""
    (key, value), = [(k, v) for k, v in row.items() if k.startswith("mean_flow_")]
    return float(value) * {"mean_flow_m3_per_s": 1.0, "mean_flow_ml_per_s": 1e-6}[key]


def _period(folder):
    return float(np.loadtxt(folder / "waveforms.csv", delimiter=",", skiprows=1)[-1, 0])


def test_adan56_uses_its_own_inflow(tmp_path, capsys):
    own, generic = tmp_path / "own", tmp_path / "generic"
    assert main(["pulse", "adan56", "--no-plots", "-o", str(own)]) == 0
    printed = capsys.readouterr().out
    inflow = bundled("adan56").with_name("adan56-inflow.csv")
    assert f"inflow {inflow} (named by the netlist)" in printed
    assert "period 1 s, stroke volume 112.9 ml, mean flow 112.9 ml/s = 6.774 l/min, heart rate 60 bpm" in printed
    assert main(["pulse", "adan56", "--no-plots", "--inflow", str(bundled_inflow_path()), "-o", str(generic)]) == 0
    assert f"inflow {bundled_inflow_path()} (--inflow)" in capsys.readouterr().out
    a, b = _root(own), _root(generic)
    assert float(a["systolic_mmHg"]) - float(b["systolic_mmHg"]) > 5.0  # the pulse is the tree's own now
    # the network is linear: the mean pressure is the mean inflow times the steady input resistance
    mean_own = inflow_summary(*read_inflow(inflow)).mean_flow
    mean_generic = inflow_summary(*read_inflow(bundled_inflow_path())).mean_flow
    # two %.6g values: <= 1e-5 (measured 4.3e-6, of 105.391 and 96.2281's 5.3e-6); 2e-5 leaves 2x
    assert float(a["mean_mmHg"]) / float(b["mean_mmHg"]) == pytest.approx(mean_own / mean_generic, rel=2e-5)
    assert _mean_flow(a) == pytest.approx(mean_own, rel=1e-5, abs=0)  # %.6g (measured 3.0e-6 of 4.4e-6); 1.1e-4 m³/s
    assert _period(own) == pytest.approx(1.0, abs=1e-6) and _period(generic) == pytest.approx(0.955, abs=1e-6)  # %.6f


def test_without_a_named_inflow_the_generic_one_says_so(tmp_path, capsys):
    assert main(["pulse", "bifurcation", "--no-plots", "--harmonics", "5", "-o", str(tmp_path / "out")]) == 0
    assert (f"inflow bundled generic aortic inflow {bundled_inflow_path()} (no inflow named in the netlist)"
            in capsys.readouterr().out)


def test_an_inline_inflow(tmp_path, capsys):
    text = bundled("bifurcation").read_text()
    assert 'kind = "flow"' in text
    text = text.replace('kind = "flow"', 'kind = "flow"\ninflow = { t = [0, 0.2, 0.4, 1.0], flow = [0, 300, 0, 0], '
                                         'units = ["s", "ml/s"] }', 1)
    netlist = tmp_path / "inline.toml"
    netlist.write_text(text)
    out = tmp_path / "out"
    assert main(["pulse", str(netlist), "--no-plots", "--harmonics", "10", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert f"inflow inline table in {netlist} (named by the netlist)" in printed
    assert "stroke volume 60 ml, mean flow 60 ml/s = 3.6 l/min, heart rate 60 bpm" in printed
    assert float(_root(out)["mean_mmHg"]) == pytest.approx(60e-6 * BIFURCATION_R / MMHG, rel=1e-5)  # %.6g: 2x


@pytest.mark.parametrize("options, sv_ml, bpm", [
    (["--stroke-volume", "70", "--heart-rate", "75"], 70, 75),
    (["--cardiac-output", "5", "--heart-rate", "75"], 200 / 3, 75),
    (["--cardiac-output", "5.25", "--stroke-volume", "70"], 70, 75),
    (["--stroke-volume", "70", "--heart-rate", "75", "--cardiac-output", "5.25"], 70, 75),
    (["--heart-rate", "75", "--rescale-method", "stretch"], None, 75),  # the generic inflow's own SV kept
], ids=["sv-hr", "co-hr", "co-sv", "all-three", "stretch"])
def test_rescaling(tmp_path, capsys, options, sv_ml, bpm):
    sv_ml = sv_ml or inflow_summary(*read_inflow(bundled_inflow_path())).stroke_volume_ml
    out = tmp_path / "out"
    assert main(["pulse", "bifurcation", "--no-plots", "--harmonics", "10", "-o", str(out)] + options) == 0
    printed = capsys.readouterr().out
    assert "as given: period 0.955 s, stroke volume 98.45 ml" in printed
    assert f"rescaled: period 0.8 s, stroke volume {sv_ml:.4g} ml" in printed
    assert ("stretch: every time x0.8377" if "stretch" in options else "pwdb rule: ejection 0.3118 -> ") in printed
    assert _period(out) == pytest.approx(60 / bpm, abs=1e-6)  # %.6f: <= 5e-7 s (measured 0)
    mean_flow = sv_ml * 1e-6 * bpm / 60
    root = _root(out)
    assert _mean_flow(root) == pytest.approx(mean_flow, rel=1e-5, abs=0)  # %.6g (measured <= 2e-6); ~1e-4 m³/s
    # %.6g: <= 5e-6 (measured <= 9e-7); 1e-5 leaves 2x
    assert float(root["mean_mmHg"]) == pytest.approx(mean_flow * BIFURCATION_R / MMHG, rel=1e-5)


def test_the_pwdb_rule_shortens_ejection_less_than_the_beat(tmp_path, capsys):
    """Benchmark 2's inflow from 62.8 to 90 bpm: the beat shortens by 30 %, ejection by 8 % (Weissler's ratio)."""
    out = tmp_path / "out"
    assert main(["pulse", "boileau2015-upper-thoracic-aorta", "--no-plots", "--harmonics", "10", "--heart-rate", "90",
                 "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "pwdb rule: ejection 0.3118 -> 0.2858 s (x0.9166, Weissler 1961)" in printed
    assert _period(out) == pytest.approx(60 / 90, abs=1e-6)  # %.6f: <= 5e-7 s


@pytest.mark.parametrize("options, pieces", [
    (["--stroke-volume", "70", "--heart-rate", "72", "--cardiac-output", "6"],
     ["stroke volume 70 ml × heart rate 72 bpm = 5.04 l/min", "cardiac output 6 l/min", "any two"]),
    (["--heart-rate", "-60"], ["--heart-rate must be a positive number, got -60"]),
    (["--stroke-volume", "0"], ["--stroke-volume must be a positive number, got 0"]),
    (["--cardiac-output", "nan"], ["--cardiac-output must be a positive number, got nan"]),
], ids=["conflict", "negative-hr", "zero-sv", "nan-co"])
def test_bad_rescaling_is_one_message_and_no_output(tmp_path, options, pieces):
    """Through the real entry point: exit 1, one line, no traceback, no output folder."""
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "lineanalog", "pulse", "bifurcation", "--no-plots", "-o", str(out)]
                            + options, capture_output=True, text=True, timeout=120)
    assert result.returncode == 1, result.stderr
    assert "Traceback" not in result.stderr and len(result.stderr.strip().splitlines()) == 1
    for piece in pieces:
        assert piece in result.stderr
    assert not out.exists()
    assert result.stdout == ""


def test_the_pwdb_rule_refuses_a_carotid_inflow_and_stretch_takes_it(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["pulse", "boileau2015-common-carotid", "--no-plots", "--heart-rate", "70", "-o", str(out)]) == 1
    error = capsys.readouterr().err
    assert "boileau2015-common-carotid-inflow.csv" in error and "end of ejection cannot be found" in error
    assert "--rescale-method stretch" in error
    assert not out.exists()
    assert main(["pulse", "boileau2015-common-carotid", "--no-plots", "--heart-rate", "70", "--rescale-method",
                 "stretch", "-o", str(out)]) == 0
    assert "rescaled: period 0.8571 s, stroke volume 7.15 ml" in capsys.readouterr().out
    assert _period(out) == pytest.approx(60 / 70, abs=1e-6)  # %.6f: <= 5e-7 s
