"""Step fronts in tapered ladders against the paper's step-wave law (eq. 10) with the default reading of
``lineanalog step``: the same amplitude whatever the run's duration, within a derived error budget.

The budget of a reading at s, relative to eq. 10 (``step_wave_amplitude``; half the source step at s = 0 for a
matched source), has three parts:

* the reading rule's own error on the ladder's front, :func:`airy_reading_bias` of the window in rise times
  (+0.70 % at ten; the rise and the overshoot and ringing behind it, averaged by the Hann weights).  It is a known
  bias and is subtracted;
* the discretisation of the taper: the ladder is a chain of uniform cells, each joined to the next by a step
  junction whose Γ is eq. 7 for one cell, Γ_cell = ½ |d ln(c/A0)/ds| Δx.  The reflection stream of eq. 9 reaches
  the site as a staircase of such steps, not a ramp, and the site's pressure is interpolated between nodes a cell
  apart; either shifts the level read behind the front by up to Γ_cell of it (largest over the cell either side);
* the ladder front's departure from the Airy shape the bias assumes, which depends only on the cells crossed:
  measured on a uniform matched ladder with the same cells, whose exact front is half the step.

The site on the matched end node is left out of the comparison with eq. 10: there the front meets the end's
resistance ρc/A0, which the last cell of a taper does not match to first order in Δx (it reads 1.2 % low at
200 cells, 0.5 % at 400); it is still checked for not changing with the duration.
"""

from __future__ import annotations

import csv
import dataclasses

import numpy as np
import pytest

import lineanalog
from lineanalog.cli import main
from lineanalog.model.boundary import Source
from lineanalog.model.network import Discretisation
from lineanalog.physics.theory import front_arrival_time, impedance_log_gradient, step_wave_amplitude
from lineanalog.time.fronts import airy_reading_bias, first_fronts
from lineanalog.time.transient import Step, simulate

FRACTIONS = (0.0, 0.25, 0.5, 0.75)


def _matched(network, cells):
    source = Source(node=network.source.node, kind="pressure", amplitude=1.0, impedance="matched")
    return dataclasses.replace(network, source=source, check_on_init=False,
                               discretisation=Discretisation(shape="T", cells_per_wavelength=None, cells=cells))


def _bias(record):
    return airy_reading_bias(record.window / record.rise_time) if record.window < 50 * record.rise_time else 0.0


def _cell_reflection(vessel, s, cells):
    """Γ_cell = ½ |d ln(c/A0)/ds| Δx (eq. 7 for one cell), the largest over the cell either side of s."""
    dx = vessel.length / cells
    points = np.clip(np.linspace(s - dx, s + dx, 9), 0.0, vessel.length)
    return 0.5 * dx * max(abs(impedance_log_gradient(vessel, p)) for p in points)


def _shape_departure(cells):
    """Largest |reading − ½ (1 + Airy bias)| / ½ over the sites of a uniform matched ladder of ``cells`` cells."""
    uniform = _matched(lineanalog.examples.load("uniform-matched"), cells)
    vessel = uniform.vessels[0]
    sites = [(vessel.name, f * vessel.length) for f in FRACTIONS]
    run = simulate(uniform, Step(1.0), t_end=2.0 * float(vessel.transit_time()[0]), sites=sites, everywhere=False)
    return max(abs(r.amplitude / 0.5 - 1 - _bias(r)) for r in first_fronts(run, sites, 1.0))


@pytest.mark.parametrize("name", ["dog-aorta-fig6", "fig5-tube"])
def test_taper_fronts_follow_eq_10_whatever_the_duration(name):
    """Matched pressure step into the paper's Fig. 6 dog aorta and Fig. 5 tube (matched end), 200 cells, runs of
    1.25, 2 and 4 transit times: the amplitude read at the source, a quarter, half and three quarters of the way is
    the same in every run, and within the budget of the module notes of eq. 10; arrivals within 0.2 % of ∫ds/c."""
    cells = 200
    network = _matched(lineanalog.examples.load(name), cells)
    vessel = network.vessels[0]
    transit = float(vessel.transit_time()[0])
    sites = [(vessel.name, f * vessel.length) for f in FRACTIONS] + [(vessel.name, vessel.length)]
    readings = {}
    for duration in (1.25, 2.0, 4.0):
        run = simulate(network, Step(1.0), t_end=duration * transit, sites=sites, everywhere=False)
        readings[duration] = first_fronts(run, sites, 1.0)
    for duration, records in readings.items():
        for r, ref in zip(records, readings[4.0]):
            if not r.read:  # only the end node in the shortest run: its window runs past the end of the run
                assert (duration, r.s, r.status) == (1.25, vessel.length, "window off record")
                continue
            assert r.amplitude == pytest.approx(ref.amplitude, rel=1e-12)  # the same samples, the same reading
            assert r.arrival == pytest.approx(ref.arrival, rel=1e-12, abs=0)  # abs=0: arrivals of 4.5e-5 s
    shape = _shape_departure(cells)
    for r in readings[4.0][:len(FRACTIONS)]:
        eq10 = 0.5 * float(step_wave_amplitude(vessel, r.s))
        assert r.theory_amplitude == pytest.approx(eq10, rel=1e-9)  # the ray theory is eq. 10 along one vessel
        budget = _cell_reflection(vessel, r.s, cells) + shape
        error = r.amplitude / eq10 - 1 - _bias(r)
        print(f"{name} s = {r.s / vessel.length:.2f} l: reading / eq. 10 − 1 = {r.amplitude / eq10 - 1:+.5f}, "
              f"less the Airy bias {error:+.5f}, budget {budget:.5f}")
        assert abs(error) <= budget
        arrival = float(front_arrival_time(vessel, r.s))
        assert abs(r.arrival - arrival) <= 2e-3 * arrival + 0.5 * run.dt  # the 1/3 crossing, O(m^(-4/3))


def _rows(path):
    with open(path, newline="") as handle:
        return list(csv.DictReader(handle))


def test_the_step_command_reads_the_source_front_to_eq_10_at_every_duration(tmp_path, capsys):
    """``lineanalog step dog-aorta-fig6 --matched-source --cells 200 --sites-per-vessel 5``: at 0.2, 0.6 and 1.2 s
    the source front reads half the step (eq. 10 at s = 0) within the budget of the module notes.  It read
    +81 % at 0.6 s when the window came from the largest excursion of the record (the taper's reflections raise
    the source pressure to 1.86 times the front over the run); every site now reads the same at every duration."""
    network = lineanalog.examples.load("dog-aorta-fig6")
    vessel = network.vessels[0]
    budget = _cell_reflection(vessel, 0.0, 200) + _shape_departure(200)
    tables = {}
    for duration in ("0.2", "0.6", "1.2"):
        out = tmp_path / duration
        assert main(["step", "dog-aorta-fig6", "--matched-source", "--cells", "200", "--sites-per-vessel", "5",
                     "--no-plots", "--duration", duration, "-o", str(out)]) == 0
        assert "[" not in capsys.readouterr().out.split("amplitude")[-1]  # no site flagged
        tables[duration] = {r["site"]: r for r in _rows(out / "fronts.csv")}
        source = tables[duration]["heart"]
        theory = float(source["amplitude_theory_dyn_per_cm2"])
        assert float(source["amplitude_dyn_per_cm2"]) / theory - 1 == pytest.approx(0.0, abs=budget)
    for site, row in tables["0.2"].items():
        for duration in ("0.6", "1.2"):
            assert tables[duration][site]["amplitude_dyn_per_cm2"] == row["amplitude_dyn_per_cm2"]


def test_the_step_command_flags_what_it_cannot_read(tmp_path, capsys):
    """A run too short for the fronts at the far end: those sites are in the table and the CSV with their status
    and no number; the others are read as in a long run."""
    out = tmp_path / "short"
    assert main(["step", "dog-aorta-fig6", "--matched-source", "--cells", "200", "--sites-per-vessel", "5",
                 "--no-plots", "--duration", "0.1", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "[off record] no reading at 2 site(s) (aorta@0.75l, iliac)" in printed
    rows = {r["site"]: r for r in _rows(out / "fronts.csv")}
    for site in ("aorta@0.75l", "iliac"):
        assert rows[site]["status"] == "window off record" and rows[site]["amplitude_dyn_per_cm2"] == ""
        assert rows[site]["arrival_s"] == "" and float(rows[site]["amplitude_theory_dyn_per_cm2"]) > 0
        assert "run longer" in rows[site]["note"]
    assert rows["heart"]["status"] == "ok" and rows["heart"]["note"] == ""
    from lineanalog.commands.step import FLAGS, REASONS
    from lineanalog.time import fronts

    statuses = {fronts.NO_FRONT, fronts.WINDOW_OFF_RECORD, fronts.RINGING_NOT_SETTLED, fronts.UNRESOLVED}
    assert set(FLAGS) == set(REASONS) == statuses


def test_reflected_fronts_at_a_step_junction_follow_eq_6():
    """A matched pressure step into a parent (2 cm², 500 cm/s) joined to one daughter (0.6 cm², 700 cm/s), both
    400 cells, matched ends: find_fronts at 10 cm and 25 cm down the parent finds the incident front (half the
    step) and the one reflected at the junction (Γ of eq. 6 times it), each to the Airy bias of its window.  The
    reflected front is read on the incident one's tail: its budget adds that front's ringing envelope at the start
    of the reflected one's window (π^{-1/2} ζ^{-3/4} of it, before averaging) and Γ_cell = 0 (uniform vessels)."""
    from lineanalog.physics.theory import step_junction_reflection
    from lineanalog.time.fronts import find_fronts, quiet_time, ringing_period

    body = """
[netlist]
units = "CGS"
[blood]
density = 1.05
[analysis]
frequencies = [1]
[discretisation]
shape = "T"
cells = 400
[[vessel]]
name = "parent"
proximal = "root"
distal = "junction"
length = 30
area = 2.0
wave_speed = 500
[[vessel]]
name = "daughter"
proximal = "junction"
distal = "end"
length = 30
area = 0.6
wave_speed = 700
[[termination]]
node = "end"
kind = "matched"
[source]
node = "root"
kind = "pressure"
amplitude = 100
impedance = "matched"
"""
    network = lineanalog.parse_netlist(body, source="<junction>")
    gamma = float(step_junction_reflection(500.0, 2.0, 700.0, 0.6))
    sites = [("parent", 0.10), ("parent", 0.25)]
    run = simulate(network, Step(100.0), t_end=0.2, sites=sites, everywhere=False)
    shape = _shape_departure(400)
    for j, (vessel, s) in enumerate(sites):
        cap = quiet_time(network, vessel, s)
        fronts = find_fronts(run.t, run.site_pressure[:, j], before=0.0, max_window=cap,
                             ringing_period=ringing_period(run.circuit, vessel, s))
        assert [f.status for f in fronts] == ["ok", "ok"]
        incident, reflected = fronts
        width = incident.rise_time / 2.17  # W of the incident Airy front (10-90 % rise = 2.17 W)
        zeta = (reflected.arrival - reflected.window - incident.arrival) / width
        ringing = np.pi ** -0.5 * zeta ** -0.75 * abs(incident.amplitude)
        # arrivals: 5e-4 for the 1/3 crossing at 400 cells (tests/test_fronts.py), and for the reflected front the
        # incident one's ringing at its arrival over its slope there, |A| Ai(0) / W
        assert incident.arrival == pytest.approx(s / 5.0, rel=5e-4, abs=run.dt)
        at_arrival = np.pi ** -0.5 * ((reflected.arrival - incident.arrival) / width) ** -0.75 * incident.amplitude
        slope = abs(reflected.amplitude) * 0.3550 / (reflected.rise_time / 2.17)
        # the two terms named above the incident's check: 5e-4, and the ringing at arrival over the slope + one step
        assert reflected.arrival == pytest.approx((0.60 - s) / 5.0, rel=5e-4, abs=at_arrival / slope + run.dt)
        expected_incident = 50.0 * (1 + airy_reading_bias(incident.window / incident.rise_time))
        expected_reflected = gamma * 50.0 * (1 + airy_reading_bias(reflected.window / reflected.rise_time))
        print(f"site {s} m: incident {incident.amplitude:.4f} (expected {expected_incident:.4f}), reflected "
              f"{reflected.amplitude:.4f} (expected {expected_reflected:.4f}, ringing bound {ringing:.4f})")
        assert incident.amplitude == pytest.approx(expected_incident, abs=shape * 50.0)
        assert reflected.amplitude == pytest.approx(expected_reflected, abs=shape * abs(gamma) * 50.0 + ringing)
