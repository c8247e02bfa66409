"""The cohort's tolerance-rule counts (lineanalog.study.cohort.rule_counts) cover every subject's own: for a handful
of the database's subjects, each segment's count is at least what the library's rule
(lineanalog.circuit.cells.cell_counts, the counts ``run`` builds its T cells with) gives it in that subject's own
network, the T law's centre-node term B (lineanalog.circuit.cells.t_node_coefficients) and each subject's own loss
factor included, so the ophthalmic arteries get more cells than the propagation law alone gave them."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

from lineanalog.circuit.cells import LAW_SAFETY, cell_counts, electrical_lengths, t_node_coefficients, transit_times
from lineanalog.study import cohort as co

EPS = np.finfo(float).eps
HARMONICS = 50
# 1 and 12, 13 (subject 1 with SV −1 and +1 SD: the same φ and B, evaluated once), the oldest and youngest ends of
# the table, and 2220, the fastest heart at 45 (the ophthalmic arteries' most demanding subject of the database)
NUMBERS = [1, 12, 13, 7, 2000, 2220, 4374]
OPHTHALMIC = [77, 79]  # PWDB segments 78, 80: radius 0.61 -> 0.31 mm over 11 mm


@pytest.fixture(scope="module")
def cohort():
    return co.generate(co.read_subjects().select(NUMBERS))


def f_max(cohort, harmonics=HARMONICS):
    return harmonics * cohort.subjects.table["hr"] / 60.0  # each subject's highest harmonic, as rule_counts


def own_counts(cohort, tolerance, harmonics=HARMONICS):
    """Each subject's counts by the library's rule on its own network (rows: subjects)."""
    counts = []
    for k in range(cohort.n):
        network = cohort.network(k)
        if tolerance is not None:
            network = dataclasses.replace(network, discretisation=dataclasses.replace(
                network.discretisation, tolerance=tolerance), check_on_init=False)
        counts.append(cell_counts(network, float(f_max(cohort, harmonics)[k]), "T"))
    return np.array(counts)


# 2 harmonics: f_max 2-3 Hz, where the losses make |γ| up to 3.2 times ω/c and that factor differs between the
# subjects (the template's at the cohort's highest frequency had left a segment a cell short)
@pytest.mark.parametrize("harmonics, tolerance", [(HARMONICS, None), (HARMONICS, 0.3), (2, None)])
def test_rule_counts_cover_every_subjects_own(cohort, harmonics, tolerance):
    counts = co.rule_counts(cohort, harmonics, tolerance)
    own = own_counts(cohort, tolerance, harmonics)
    assert np.all(counts >= own)
    # and no more than the most demanding subject's, but for rounding: the cohort's n is the same law on the same
    # profiles with T by another quadrature (a few ulp of n apart), so a ceiling may land one above
    assert np.all(counts <= own.max(axis=0) + 1)


def test_subjects_at_their_own_heart_rates_together_as_alone(cohort):
    """The subjects (four heart rates among them, so four highest harmonics) are evaluated together, each row at
    its own f_max and blood: the counts are the largest of each subject's evaluated alone.  Integers compared
    exactly: each subject's φ and B are the same elementwise operations on the same inputs in both, so only a
    rounding that moved n across a whole number could part them."""
    assert np.unique(cohort.subjects.table["hr"]).size >= 4
    alone = [co.rule_counts(co.generate(cohort.subjects.rows([k])), HARMONICS) for k in range(cohort.n)]
    np.testing.assert_array_equal(co.rule_counts(cohort, HARMONICS), np.max(alone, axis=0))


@pytest.mark.parametrize("harmonics", [HARMONICS, 2])
def test_wave_factors_are_the_librarys(cohort, harmonics):
    """λ and B of each subject's segments from the cohort's arrays equal electrical_lengths' loss factor and
    t_node_coefficients of its own network.  The profiles agree to an ulp (the same operations: radius, π r²,
    ρ c²/A, PCHIP).  λ = |√(z'y')| c/ω: a dozen roundings of ε/2 (8 ε), and three more in the library's φ/(ωT)
    (16 ε).  B is (l²/8) max of (r'/|Z0|) |Δ ln(r'A)| / Δs, r'A = 8πμ/A: an ulp of A moves Δ ln(r'A) per step by
    2 ε, relatively 2 ε over the step's |Δ ln A| = 2 |ln(r_out/r_in)|/32, plus a dozen roundings (16 ε)."""
    tab = cohort.subjects.table
    arrays = (cohort.length, cohort.inlet_radius, cohort.outlet_radius, tab["k1"], tab["k2"], tab["k3"],
              tab["density"])
    for k in range(cohort.n):
        rows, f = np.array([k]), float(f_max(cohort, harmonics)[k])
        steps, coefficients, uniform_speed = co._speed_tables(arrays, rows)
        lam, node = (a[0] for a in co._wave_factors(cohort, rows, f, steps, coefficients, uniform_speed))
        vessels = cohort.network(k).vessels
        theirs = electrical_lengths(vessels, f) / (2.0 * np.pi * f * transit_times(vessels))
        assert np.all(np.abs(lam / theirs - 1.0) <= 16 * EPS)
        theirs = t_node_coefficients(vessels, f)
        tapered = cohort.inlet_radius[k] != cohort.outlet_radius[k]
        np.testing.assert_array_equal(node[~tapered], 0.0)
        assert np.all(theirs[tapered] > 0)
        step = 2.0 * np.abs(np.log(cohort.outlet_radius[k] / cohort.inlet_radius[k]))[tapered] / 32
        assert np.all(np.abs(node[tapered] / theirs[tapered] - 1.0) <= 2 * EPS / step + 16 * EPS)
    if harmonics == 2:
        assert np.max(lam) > 2  # the losses' factor is in play


def test_ophthalmic_arteries_get_the_centre_node_cells(cohort):
    """The propagation law alone, (φ²/8 + φ³/24)/N² at each subject's own φ, gave the ophthalmic arteries fewer cells
    than the T law with B now does, in the cohort's counts and in the subjects' own."""
    budget = 1e-3 / LAW_SAFETY  # the template's tolerance
    phi = np.array([electrical_lengths(cohort.network(k).vessels, float(f_max(cohort)[k])) for k in range(cohort.n)])
    old = np.ceil(np.sqrt(np.max(phi * phi / 8.0 + phi ** 3 / 24.0, axis=0) / budget))
    counts = co.rule_counts(cohort, HARMONICS)
    own = own_counts(cohort, None).max(axis=0)
    assert np.all(counts[OPHTHALMIC] > old[OPHTHALMIC])
    assert np.all(own[OPHTHALMIC] > old[OPHTHALMIC])
    # and B never takes a cell away elsewhere
    others = np.setdiff1d(np.arange(counts.size), OPHTHALMIC)
    assert np.all(counts[others] >= old[others])
