"""Study parameters: paths resolved against the network, values applied by dataclasses.replace, and a value the
network cannot take failing its variant, not the study."""

from __future__ import annotations

import math

import numpy as np
import pytest

import lineanalog
from lineanalog.errors import StudyError
from lineanalog.study import Output, Parameter, Sampling, Study, run_study
from lineanalog.study.parameters import VariantError, apply_parameters, check_overlaps, resolve


@pytest.fixture(scope="module")
def tree():
    return lineanalog.examples.load("stergiopulos1992-55")


@pytest.fixture(scope="module")
def bifurcation():
    return lineanalog.examples.load("bifurcation")


def test_a_glob_takes_the_items_that_match_and_have_the_field(tree):
    aorta = resolve(Parameter("a", "vessel.*[Aa]ort*.stiffness", low=0.5, high=2), tree)
    assert len(aorta) == 10 and {t.name for t in aorta} >= {"Ascending aorta", "Abdominal Aorta V"}
    windkessels = resolve(Parameter("c", "termination.*.compliance", low=0.5, high=2, apply="factor"), tree)
    assert len(windkessels) == len(tree.terminations) == 28


def test_names_with_dots_and_spaces_and_explicit_lists(tree):
    targets = resolve(Parameter("arm", ["vessel.L. Radial.stiffness", "vessel.R. Radial.stiffness"], low=0.5,
                                high=2), tree)
    assert [t.name for t in targets] == ["L. Radial", "R. Radial"]


@pytest.mark.parametrize("path, message", [
    ("vessel.Aorta.stiffness", "no vessel named 'Aorta'"),
    ("vessel.*Aorto*.stiffness", "no vessel matches"),
    ("vessel.*.relaxation_time", "none of the 55 vessels"),     # an elastic tree: no wall parameter anywhere
    ("termination.d10.r3", "unknown termination field 'r3'"),
    ("organ.liver.size", "unknown kind 'organ'"),
    ("vessel.stiffness", "vessel.<names or glob>.<field>"),
])
def test_a_path_that_names_nothing_is_a_study_error_naming_parameter_and_path(tree, path, message):
    with pytest.raises(StudyError) as caught:
        resolve(Parameter("p", path, low=0.5, high=2.0, apply="factor"), tree)
    text = str(caught.value)
    assert message in text and "parameter 'p'" in text and "field 'path'" in text


def test_two_parameters_may_not_change_one_field(tree):
    first = Parameter("a", "vessel.*[Aa]ort*.stiffness", low=0.5, high=2)
    second = Parameter("b", "vessel.Ascending aorta.stiffness", low=0.5, high=2)
    targets = {p.name: resolve(p, tree) for p in (first, second)}
    with pytest.raises(StudyError, match="changed by parameter 'a'"):
        check_overlaps([first, second], targets)
    blood = Parameter("mu", "blood.viscosity", low=1e-3, high=5e-3)
    vessel = Parameter("mu_aorta", "vessel.Ascending aorta.viscosity", low=1e-3, high=5e-3)
    targets = {p.name: resolve(p, tree) for p in (blood, vessel)}
    with pytest.raises(StudyError, match="changed by parameter 'mu'"):
        check_overlaps([blood, vessel], targets)


def test_factors_scale_the_profiles_exactly(tree):
    """A stiffness factor k multiplies E, so c by √k and the compliance ∫ds/E by 1/k; a wave-speed factor k
    multiplies c; an area factor multiplies A0 and leaves E.  Constant profiles stay constants (one multiplication:
    exact to rounding, 1 ulp, so 2 ulps after the square root and the division of c)."""
    name = "Aortic arch I"  # a uniform segment: Constant profiles
    base = tree.vessel(name)
    s = np.array([0.0, 0.01])
    for field, check in (("stiffness", lambda v: v.wave_speed(s) / base.wave_speed(s) / math.sqrt(1.7)),
                         ("wave_speed", lambda v: v.wave_speed(s) / base.wave_speed(s) / 1.7),
                         ("area", lambda v: v.area(s) / base.area(s) / 1.7 * (v.stiffness(s) / base.stiffness(s)))):
        targets = resolve(Parameter("k", f"vessel.{name}.{field}", low=0.5, high=2), tree)
        variant, _ = apply_parameters(tree, None, [("k", 1.7, targets)])
        np.testing.assert_allclose(check(variant.vessel(name)), 1.0, rtol=4 * np.finfo(float).eps)
    targets = resolve(Parameter("k", f"vessel.{name}.stiffness", low=0.5, high=2), tree)
    variant, _ = apply_parameters(tree, None, [("k", 2.0, targets)])
    # abs=0: a compliance of 1.5e-10 would pass within approx's default abs=1e-12 at 0.7 % whatever rel said
    assert variant.vessel(name).compliance()[0] == pytest.approx(base.compliance()[0] / 2, rel=1e-15, abs=0)
    assert variant.vessel("Ascending aorta") is tree.vessel("Ascending aorta")  # nothing else touched


def test_a_tapered_vessel_is_scaled_by_power(tree):
    """A linear taper has no closed form to keep: Power(profile, 1, k) = k × profile, to rounding (1e-15 covers
    the product's few operations)."""
    name = "Ascending aorta"
    targets = resolve(Parameter("k", f"vessel.{name}.area", low=0.5, high=2), tree)
    variant, _ = apply_parameters(tree, None, [("k", 1.3, targets)])
    s = np.linspace(0.0, tree.vessel(name).length, 7)
    # k × p**1: the power exact, 1 rounding each side, <= 1 ε apart (measured 0.5 ε); 1e-15 = 4.5 ε; atol 0 (default)
    np.testing.assert_allclose(variant.vessel(name).area(s), 1.3 * tree.vessel(name).area(s), rtol=1e-15)


def test_length_stretches_the_vessel_its_profiles_and_sites(tree):
    name = "L. Carotid"
    targets = resolve(Parameter("L", f"vessel.{name}.length", low=0.5, high=2, apply="factor"), tree)
    variant, _ = apply_parameters(tree, None, [("L", 1.5, targets)])
    old, new = tree.vessel(name), variant.vessel(name)
    # one product each side (<= 1 ε; measured 0); abs=0: lengths of 0.2 m, where approx's abs=1e-12 is 5e-12 relative
    assert new.length == pytest.approx(1.5 * old.length, rel=1e-15, abs=0)
    # s/L on the stretched vessel vs the old: 2 roundings in the position, × d ln A / d ln s <= 1, + 2 in the
    # interpolation: 4 ε = 8.9e-16, too close to the 1e-15 this had (measured 0); 4e-15 leaves 4.5x
    np.testing.assert_allclose(new.area(np.array([1.5 * 0.03])), old.area(np.array([0.03])), rtol=4e-15)
    assert variant.sites["carotid"][1] == pytest.approx(1.5 * tree.sites["carotid"][1], rel=1e-15, abs=0)  # as length


def test_terminations_blood_and_stroke_volume(bifurcation):
    r2 = resolve(Parameter("r2", "termination.*.r2", low=0.5, high=2, apply="factor"), bifurcation)
    mu = resolve(Parameter("mu", "blood.viscosity", low=1e-3, high=5e-3), bifurcation)
    sv = resolve(Parameter("sv", "source.inflow.stroke_volume", low=50e-6, high=90e-6), bifurcation)
    t = np.array([0.0, 0.1, 0.3, 0.35, 0.4, 1.0])
    q = np.array([0.0, 400e-6, 0.0, -50e-6, 0.0, 0.0])
    variant, (t2, q2) = apply_parameters(bifurcation, (t, q), [("r2", 2.0, r2), ("mu", 4e-3, mu), ("sv", 7e-5, sv)],
                                         rescale_method="stretch")
    for node, termination in variant.terminations.items():
        assert termination.r2 == 2.0 * bifurcation.terminations[node].r2
    assert variant.viscosity == 4e-3 and all(v.viscosity == 4e-3 for v in variant.vessels)
    # the stretch rule at the same heart rate only multiplies the flow; the trapezoidal volume is exact to rounding
    assert np.trapezoid(q2, t2) == pytest.approx(7e-5, rel=1e-14, abs=0)  # abs=0: 7e-5 m³
    np.testing.assert_array_equal(t2, t)


@pytest.mark.parametrize("parameter, value, message", [
    (Parameter("r2", "termination.left-end.r2", low=-1e3, high=1e9), -5.0, "field 'r2': must be nonnegative"),
    (Parameter("k", "vessel.parent.stiffness", low=0.1, high=2), 0.0, "the factor: must be positive"),
    (Parameter("wk", "termination.*.r1", low=-1.0, high=1.0, apply="factor"), -1.0, "the factor"),
])
def test_a_value_the_network_cannot_take_raises_a_variant_error(bifurcation, parameter, value, message):
    with pytest.raises(VariantError) as caught:
        apply_parameters(bifurcation, None, [(parameter.name, value, resolve(parameter, bifurcation))])
    assert message in str(caught.value) and f"parameter '{parameter.name}'" in str(caught.value)


def test_a_failed_variant_is_recorded_and_the_study_goes_on():
    """R2 from -1e9 to +1e10 Pa·s/m³ on a grid: the negative level fails with its message, the others are
    computed, and the failed one's outputs are NaN."""
    study = Study(network="bifurcation",
                  parameters=[Parameter("r2", "termination.left-end.r2", values=(-1e9, 1e9, 1e10))],
                  outputs=["tpr", "zin"], sampling=Sampling("grid"))
    ds = run_study(study)
    assert ds["status"].values.tolist() == [2, 1, 1]
    assert "termination at node 'left-end', field 'r2'" in str(ds["message"].values[0])
    assert np.isnan(ds["tpr"].values[0]) and np.all(np.isnan(ds["zin"].values[0].real))
    assert np.all(np.isfinite(ds["tpr"].values[1:]))
    # TPR = Z_in(0): the two beds in parallel, R1 + R2 each (Windkessels' capacitors pass no steady flow)
    net = lineanalog.examples.load("bifurcation")
    right = net.terminations["right-end"].r1 + net.terminations["right-end"].r2
    for k, r2 in ((1, 1e9), (2, 1e10)):
        left = net.terminations["left-end"].r1 + r2
        # lossless vessels: Z_in(0) is the loads in parallel; the steady solve is a few operations per cell on some
        # hundred cells, so its rounding stays below 1e-13; 1e-12 leaves room
        assert ds["tpr"].values[k] == pytest.approx(1 / (1 / left + 1 / right), rel=1e-12)


def test_a_free_parameter_changes_nothing_and_reaches_the_callable():
    study = Study(network=None, parameters=[Parameter("x", values=(1.0, 2.0))],
                  outputs=[Output("twice", lambda v: 2 * v.parameters["x"])], sampling=Sampling("grid"))
    assert run_study(study)["twice"].values.tolist() == [2.0, 4.0]


def test_importing_the_study_layer_loads_none_of_its_optional_packages():
    """xarray, Zarr, Dask, SALib, tqdm and h5netcdf are imported inside the functions that use them: ``import
    lineanalog.study`` (and so ``import lineanalog``) stays light."""
    import subprocess
    import sys

    script = ("import sys, lineanalog.study; heavy = [m for m in ('xarray', 'zarr', 'dask', 'distributed', 'SALib', "
              "'tqdm', 'h5netcdf', 'pandas', 'matplotlib') if m in sys.modules]; print(heavy)")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, check=True)
    assert done.stdout.strip() == "[]"


def test_heart_rate_and_stroke_volume_rescale_the_inflow_together(bifurcation):
    """Both targets reach the beat in one rescaling: the period is 1/HR exactly (the stretch rule divides the
    times by the rate ratio: a few ulps), the stroke volume is the target (trapezoidal volume, rounding), and
    the PWDB rule, whose ejection time depends on both, gives what one call of rescale_inflow gives."""
    from lineanalog.model import units
    from lineanalog.time.inflow import rescale_inflow

    hr = resolve(Parameter("hr", "source.inflow.heart_rate", low=1.0, high=2.0), bifurcation)
    sv = resolve(Parameter("sv", "source.inflow.stroke_volume", low=50e-6, high=90e-6), bifurcation)
    t = np.array([0.0, 0.1, 0.3, 0.35, 0.4, 1.0])
    q = np.array([0.0, 400e-6, 0.0, -50e-6, 0.0, 0.0])
    rate = units.to_si("90 bpm", "frequency")
    assert rate == pytest.approx(1.5, rel=1e-15)  # 90 / 60: 1 rounding (measured exact)
    _, (t2, q2) = apply_parameters(bifurcation, (t, q), [("hr", rate, hr), ("sv", 7e-5, sv)],
                                   rescale_method="stretch")
    assert t2[-1] - t2[0] == pytest.approx(1 / 1.5, rel=1e-15)  # 1 / 1.5 each side, 1-2 roundings (measured 0)
    # the volume is scaled by 7e-5 / trapezoid and summed again: 2 trapezoids of 5 intervals (19 ε each) + 2 = 40 ε
    # = 8.9e-15 worst (measured 0); 2e-14 leaves 2x; abs=0 as 7e-5 m³ is within approx's default abs=1e-12 of 1.4e-8
    assert np.trapezoid(q2, t2) == pytest.approx(7e-5, rel=2e-14, abs=0)
    _, (t3, q3) = apply_parameters(bifurcation, (t, q), [("hr", rate, hr), ("sv", 7e-5, sv)])
    once = rescale_inflow(t, q, stroke_volume=7e-5, heart_rate=1.5, method="pwdb")
    np.testing.assert_array_equal(t3, once.t)
    np.testing.assert_array_equal(q3, once.q)


def test_the_three_beat_fields_cannot_all_vary(bifurcation):
    from lineanalog.study.parameters import check_overlaps

    parameters = [Parameter("sv", "source.inflow.stroke_volume", low=50e-6, high=90e-6),
                  Parameter("hr", "source.inflow.heart_rate", low=1.0, high=2.0),
                  Parameter("co", "source.inflow.cardiac_output", low=50e-6, high=90e-6)]
    resolved = {p.name: resolve(p, bifurcation) for p in parameters}
    with pytest.raises(StudyError, match="cannot all vary"):
        check_overlaps(parameters, resolved)
    check_overlaps(parameters[:2], resolved)


def test_a_heart_rate_study_gives_beat_fractions_and_the_mean_pressure_follows_the_rate():
    """Stroke volume kept, heart rate 60 and 90 bpm: the mean flow, and with it the mean pressure Q̄·Z_in(0) of
    the lossless bifurcation, grows by 1.5 exactly.  The mean of the beat's samples is its zeroth harmonic to the
    rounding of summing 256 samples (~256 ε times the ratio of the pulse to the mean, ~1e-13); 1e-12 leaves room.
    The waveforms of both share a time axis of beat fractions, labelled so."""
    study = Study(network="bifurcation", parameters=[Parameter("hr", "source.inflow.heart_rate",
                                                               values=(1.0, 1.5))],
                  outputs=["pressure@root", "mean_pressure@root"], sampling=Sampling("grid"))
    ds = run_study(study)
    assert ds["time"].attrs["units"] == "1" and ds["time"].values[-1] == 1.0
    mean = ds["mean_pressure@root"].values
    assert mean[1] / mean[0] == pytest.approx(1.5, rel=1e-12)  # 256 samples' sum: ~1e-13 (docstring); 10x
    assert np.all(np.isfinite(ds["pressure@root"].values))
