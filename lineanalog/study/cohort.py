r"""The Pulse Wave Database cohort (Charlton et al. 2019): its 4,374 virtual subjects regenerated from the database's
model configurations by the database's own rules, and each solved for waveforms and indices at the database's sites.

The database varies six properties of a 116-segment adult tree in combination (heart rate, stroke volume, ejection
time, the large arteries' diameter, the mean pressure through the peripheral resistance, and the pulse wave velocity
through the stiffness law) by −1, 0 and +1 SD about each age's mean, at the ages 25, 35, … 75: 6 × 3⁶ = 4,374
subjects.  Its published table ``pwdb_model_configs.csv`` holds each subject's scalars (age, HR, SV, LVET, PVR,
the stiffness coefficients k1, k2, k3, the compliance scale, outflow pressure, blood properties); the
``pwdb_model_variations.csv`` table says how many SD each property was moved.  The rest, written here as the
database's MATLAB does it (peterhcharlton/pwdb, MIT licence, commit 5a0d472; read, not copied):

=====================================  ===============================================================================
rule                                   source (``calculate_pwdb_input_parameters.m`` unless named)
=====================================  ===============================================================================
proximal-aortic length with age        segments 1 and 2 scaled by the straight-line fit of Hickson et al. 2010's
                                       lengths over age, relative to its value at 25 (lines 1259–1291; data
                                       2072–2081; the fit 2206–2220): :func:`length_scale`
large-artery diameter with age and     every segment of mean radius ≥ 3.462 mm·√1.5 (and the inlet of every segment
``DIA``                                fed by one) scaled by the mean over four sites of the fitted diameter relative
                                       to 25, times 1 + DIA·0.09 (lines 1293–1338; data 2027–2070; SD 1315):
                                       :func:`diameter_scale`, :func:`enlarged_segments`
stiffness law                          E h / r0 = k1 e^{k2 r0} + k3 (CGS, r0 in cm), c² = (2/3) E h / (ρ r0) (lines
                                       1939–1945; ``create_input_files_for_a_simulation.m`` 232–233):
                                       :func:`wave_speed`
terminal Windkessels                   16 vascular beds' R and C (lines 2355–2362), shared among a bed's terminal
                                       segments ∝ their outlet area (C) and ∝ 1/area (R, plus the segment's Z0),
                                       then every R_T scaled so their parallel sum is the subject's PVR; C by the
                                       subject's compliance scale (``create_input_files_for_a_simulation.m``
                                       220–323): :func:`windkessels`
aortic inflow                          the template's upstroke kept (time to peak flow fixed), the downstroke mapped
                                       to end at the LVET, the valve-closure backflow at (309/282)·LVET, diastole
                                       filling the beat of 60/HR; backflow volume to RFV, forward to SV + RFV
                                       (``AorticFlowWave_orig.m`` lines 372–431, T_dia 177–179): :func:`inflows`
prescribed cf-PWV                      the path carotid–femoral at each segment's mean-radius wave speed (lines
                                       1891–1937; k3 was fitted by ``fminsearch`` to this): :func:`prescribed_cf_pwv`
=====================================  ===============================================================================

The network of each subject is the bundled ``pwdb-baseline`` netlist (subject 1, transcribed from the database's
``pwdb_geo_0001.csv`` by ``netlists/literature/transcribe.py``) with that subject's lengths, radii, wave-speed
tables, Voigt relaxation times and Windkessels put in by the same formulas the transcription uses, so subject 1 *is*
the bundled network (``tests/study/test_cohort.py``; :meth:`Cohort.network` builds it).

Every subject has the template's topology, so all of them share one circuit (:class:`SharedCircuit`): the cells
per segment are the same for every subject (``cells``, :func:`parse_cells`: the tolerance rule at each segment's
most demanding subject, or N T or exact cells per segment), and a subject differs only by its element values.
Those are formed for all the subjects of a chunk at once from the rules' arrays (:func:`cell_values`: no Network,
no ``build_circuit`` per subject; ``tests/study/test_cohort_shared.py`` shows them equal to the subject's own
circuit's), and each subject is solved at its own harmonics by the compiled loop kernel on the shared circuit's
:class:`~lineanalog.frequency.loops.LoopPlan` (:func:`solve_shared`; pwdb has 8 loops), then the waveforms and
indices of the whole chunk are formed together.

Sites (:data:`SITES`) are the database's thirteen (``export_pwdb.m`` lines 1526–1528: segment and fraction of its
length), named here in snake case; ``root`` is the aortic root (the source node), as elsewhere in lineanalog.

Results go through the study store (:mod:`lineanalog.study.store`), chunk by chunk, serially or on Dask, with
``resume`` as for sweeps (:func:`run_cohort`); with a store, each chunk's process writes its results into the
chunk's own region of it (:func:`run_chunk`), so nothing passes through the client but timings.

Units: SI throughout (the database's CGS coefficients are converted where they are read).
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import math
import time
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

from lineanalog._moved import renamed
from lineanalog.errors import InputFileError, LineanalogError, SolveError, StudyError
from lineanalog.study.runner import ChunkedPlan

__all__ = ["DATA", "SITES", "PWV_PATHS", "CONFIG_COLUMNS", "BEDS", "BED_PARAMETERS", "Subjects", "Cohort",
           "read_subjects", "generate", "length_scale", "diameter_scale", "enlarged_segments", "wave_speed",
           "windkessels", "inflows", "prescribed_cf_pwv", "cohort_outputs", "stratified_subjects",
           "parse_subjects", "run_cohort", "CohortRun", "series_indices", "IN_VIVO", "CELL_CHOICES", "DEFAULT_CELLS",
           "parse_cells", "SharedCircuit", "shared_circuit", "rule_counts", "cell_values", "solve_shared",
           "compute_chunk", "run_chunk", "subjects_per_chunk"]

DATA = Path(__file__).resolve().parents[1] / "data" / "charlton2019-pwdb"
"""The database's tables bundled with the package (see ``lineanalog/data/README.md``)."""

CONFIGS = DATA / "pwdb_model_configs.csv"
VARIATIONS = DATA / "pwdb_model_variations.csv"
TEMPLATE = "pwdb-baseline"

MMHG_PWDB = 133.33
"""Pa per mmHg as the database's MATLAB writes it (its Windkessel tables are in mmHg·s/ml and ml/mmHg)."""

CONFIG_COLUMNS = {
    "subject": "Subject Number", "age": "age [years]", "hr": "hr [bpm]", "sv": "sv [ml]", "pft": "pft [ms]",
    "rfv": "rfv [ml]", "dbp": "dbp [mmHg]", "mbp": "mbp [mmHg]", "viscosity": "viscosity [Pa s]",
    "pvc": "pvc [scaling factor]", "p_out": "p_out [mmHg]", "density": "density [kg /m^3]", "lvet": "lvet [ms]",
    "pvr": "pvr [Pa s/m^3]", "b0": "b0 [g/s]", "b1": "b1 [g cm/s]", "k1": "k1 [g/s^2/cm]", "k2": "k2 [/cm]",
    "k3": "k3 [g/s^2/cm]"}
"""Short name → the column of ``pwdb_model_configs.csv`` read (every one must be there)."""

POSITIVE = ("age", "hr", "sv", "pft", "mbp", "viscosity", "pvc", "density", "lvet", "pvr", "k1", "b0", "b1")
VARIATION_COLUMNS = ("DIA", "HR", "LVET", "MBP", "PWV", "SV")

SITES = {  # label: (PWDB segment, fraction of its length), export_pwdb.m lines 1526-1528
    "root": (1, 0.0), "thoracic_aorta": (18, 1.0), "abdominal_aorta": (39, 0.0), "iliac_bifurcation": (41, 1.0),
    "carotid": (15, 0.5), "superficial_temporal": (87, 1.0), "middle_cerebral": (72, 1.0), "brachial": (21, 0.75),
    "radial": (22, 1.0), "digital": (112, 1.0), "common_iliac": (44, 0.5), "femoral": (46, 0.5),
    "anterior_tibial": (49, 1.0)}
"""The database's measurement sites: AorticRoot, ThorAorta, AbdAorta, IliacBif, Carotid, SupTemporal,
SupMidCerebral, Brachial, Radial, Digital, CommonIliac, Femoral, AntTibial (``export_pwdb.m`` 1526–1528)."""

PWV_PATHS = {"cf_pwv": ("carotid", "femoral"), "pwv@brachial-radial": ("brachial", "radial"),
             "pwv@femoral-anterior_tibial": ("femoral", "anterior_tibial")}
"""Foot-to-foot pulse wave velocities reported: the database's carotid–femoral, brachial–radial and femoral–ankle
(path length by its difference convention, :func:`lineanalog.analysis.indices.path_length`)."""

BEDS = ((62, 63, 69, 70, 72, 73, 74, 76, 93, 95), (78, 80, 82, 84, 86, 88, 89, 90, 91, 92), (10, 102, 103, 104, 105),
        (24, 112, 113, 114, 115), (26,), (36,), (38,), (32,), (33,), (31,), (34, 40), (45, 51), (53,), (47,), (54, 55),
        (48, 49))
"""The terminal segments of each of the 16 vascular beds (brain, face and neck, right and left shoulder and arm,
chest, kidneys, liver, spleen, stomach, intestines, pelvis, upper and lower legs):
``create_input_files_for_a_simulation.m`` lines 245–260."""

BED_PARAMETERS = ((6.9040, 0.021726), (20.755, 0.026499), (16.852, 0.032637), (16.852, 0.032637), (10.824, 0.050811),
                  (8.368, 0.065727), (8.368, 0.065727), (21.252, 0.02606), (27.832, 0.019761), (54.084, 0.010169),
                  (10.374, 0.053018), (26.119, 0.021057), (32.29, 0.017033), (32.29, 0.017033), (14.786, 0.037197),
                  (14.824, 0.037102))
"""Each bed's resistance (mmHg·s/ml) and compliance (ml/mmHg): ``calculate_pwdb_input_parameters.m`` line 2360."""

IN_VIVO = {  # age decade mid-points 25 ... 75 years: (mean, SD), mmHg or 1
    "ages": (25, 35, 45, 55, 65, 75),
    "systolic@brachial": ((124, 10), (123, 9), (125, 9), (125, 9), (126, 9), (127, 9)),
    "pulse_pressure@brachial": ((49, 9), (47, 8), (46, 7), (46, 8), (49, 8), (51, 8)),
    "systolic@root": ((105, 8), (109, 9), (113, 9), (115, 9), (117, 9), (118, 9)),
    "pulse_pressure@root": ((30, 6), (31, 6), (34, 6), (35, 7), (39, 7), (42, 7)),
    "amplification@brachial": ((1.70, 0.14), (1.50, 0.18), (1.39, 0.15), (1.33, 0.16), (1.26, 0.13), (1.24, 0.12)),
}
"""In vivo references by age decade (20–29 … 70–79 years), male: McEniery et al. 2005 (J Am Coll Cardiol 46:1753,
Table 1), as the database's own verification takes them (``export_pwdb.m`` lines 1303–1352, the entries for the
decades 25 … 75 of its ``literature_data.age = 15:10:85``)."""

# Straight-line fits over age (fit_article_data's 'poly1', lines 2213-2220) of the data of extract_data_from_articles
_LENGTH_DATA = ((24, 34, 45, 57, 63, 73), (90, 100, 100, 108, 118, 128))            # Hickson 2010, mm (2072-2076)
_DIAMETER_DATA = (                                                                  # mm (2027-2070)
    ((24, 34, 45, 57, 63, 73), tuple(10 + 25 * np.array([35.5, 38.5, 41.75, 42.0, 44.0, 44.5]) / 47)),
    ((24, 34, 45, 57, 63, 73), tuple(10 + 25 * np.array([48, 53.5, 58.5, 58, 65, 64.5]) / 108)),
    ((24, 34, 45, 57, 63, 73), tuple(10 + 25 * np.array([29.5, 35, 38, 37, 42.5, 44]) / 108)),
    ((14, 25, 46, 60, 71), (6.9, 7.7, 8.3, 8.2, 9.0)))
_DIAMETER_SD = float(np.mean([2.4 / 25.7, 2.3 / 26.5, 2.1 / 28.8, 3.1 / 29.0]))  # Agmon 2003, SD / mean (line 1315)
BASELINE_AGE = 25.0
ENLARGED_RADIUS = 0.003462 * math.sqrt(1.5)   # m, line 1325
SYSTOLE_END = 0.309 / 0.282                   # T_dia / LVET, AorticFlowWave_orig.m 177-179
TEMPLATE_PHASES = (0.079, 0.282, 0.309)
"""The template inflow's (subject 1's) time to peak flow, ejection time and end of backflow (s): its PFT 79 ms and
LVET 282 ms in ``pwdb_model_configs.csv``, and (309/282) · LVET; the bundled curve has rows at these times."""
TABLE_POINTS = 11                              # wave-speed table of a tapered segment (as transcribe.py writes them)


def _fit(ages, values):
    slope, intercept = np.polyfit(np.asarray(ages, dtype=float), np.asarray(values, dtype=float), 1)
    return lambda age: slope * np.asarray(age, dtype=float) + intercept


# --- the rules ----------------------------------------------------------------------------------------------------
def length_scale(age):
    """The factor on the proximal aorta's length (segments 1 and 2) at ``age`` (years): the straight-line fit of
    Hickson et al. 2010's ascending-aortic lengths over age, over its value at 25 years
    (``calculate_pwdb_input_parameters.m`` lines 1259–1291: the model's 80 mm is scaled by fit(age)/fit(25); the
    database varies no length by SD).

    >>> float(length_scale(25.0)), round(float(length_scale(75.0)), 6)
    (1.0, 1.400195)
    """
    fit = _fit(*_LENGTH_DATA)
    return fit(age) / fit(BASELINE_AGE)


def diameter_scale(age, dia_sd=0.0):
    """The factor on the large arteries' radii at ``age`` (years), moved by ``dia_sd`` SD (the ``DIA`` column of
    ``pwdb_model_variations.csv``): the mean over the ascending, descending-thoracic and abdominal aorta and the
    carotid of each site's fitted diameter over its value at 25 years, times 1 + dia_sd · 0.0900 (the SD as a
    proportion of the mean, Agmon et al. 2003) (lines 1293–1321: ``prop_of_baseline``).

    >>> float(diameter_scale(25.0)), round(float(diameter_scale(25.0, -1.0)), 6)
    (1.0, 0.910002)
    """
    age = np.asarray(age, dtype=float)
    change = np.mean([100.0 * _fit(a, v)(age) / _fit(a, v)(BASELINE_AGE) for a, v in _DIAMETER_DATA], axis=0)
    return (change + np.asarray(dia_sd, dtype=float) * (_DIAMETER_SD * change)) / 100.0


def enlarged_segments(inlet_radius, outlet_radius, inlet_node, outlet_node):
    """(outlets, inlets): boolean masks of the segments whose outlet radius, and whose inlet radius, the diameter
    rule scales: every segment of mean radius ≥ 3.462 mm · √1.5, and also the inlet of every segment starting at an
    outlet node of one of them (lines 1324–1334)."""
    mean = 0.5 * (np.asarray(inlet_radius) + np.asarray(outlet_radius))
    outlets = mean >= ENLARGED_RADIUS
    inlets = outlets | np.isin(np.asarray(inlet_node), np.asarray(outlet_node)[outlets])
    return outlets, inlets


def wave_speed(radius, k1, k2, k3, density):
    """c (m/s) at radius r0 (m) by the database's stiffness law E h / r0 = k1 exp(k2 r0) + k3 with r0 in cm and
    k in CGS (g s⁻² cm⁻¹ = 0.1 Pa), c² = (2/3) E h / (ρ r0) (lines 1939–1945;
    ``create_input_files_for_a_simulation.m`` 232–233).  The expression is the one ``transcribe.py`` evaluates for
    the bundled baseline, term for term.

    >>> round(float(wave_speed(0.018206, 3e6, -13.5, 5.3849e5, 1060.0)), 9)
    5.819561461
    """
    return np.sqrt(2.0 / (3.0 * density) * 0.1 * (k1 * np.exp(k2 * np.asarray(radius) * 100.0) + k3))


def windkessels(outlet_radius, z0, pvr, pvc):
    """Total resistance R_T (Pa·s/m³) and compliance C (m³/Pa) of every terminal segment, (n, 116) with 0 elsewhere.

    Parameters
    ----------
    outlet_radius, z0 : (n, 116)
        Outlet radius (m) and characteristic impedance ρ c / (π r²) there (Pa·s/m³) of every segment.
    pvr, pvc : (n,)
        The subject's peripheral vascular resistance (Pa·s/m³) and compliance scale (1 at 25 years).

    Notes
    -----
    ``create_input_files_for_a_simulation.m`` lines 262–312: bed j's R_j and C_j (:data:`BED_PARAMETERS`, mmHg·s/ml
    and ml/mmHg at 133.33 Pa/mmHg) are shared among its terminal segments i by their outlet areas A_i (A_tot their
    sum): R_i = Z0_i + R_j A_tot / A_i, C_i = pvc · C_j A_i / A_tot; then every R_i is multiplied by one factor so
    that the parallel sum of all of them is the PVR.  (R_T is R1 + R2; R1 = Z0 is the database's R1_FIXED = 0.)
    """
    outlet_radius = np.asarray(outlet_radius, dtype=float)
    n = outlet_radius.shape[0]
    r_t = np.zeros_like(outlet_radius)
    c = np.zeros_like(outlet_radius)
    for (r_bed, c_bed), bed in zip(BED_PARAMETERS, BEDS):
        cols = np.asarray(bed) - 1
        area = np.pi * outlet_radius[:, cols] ** 2
        total = area.sum(axis=1, keepdims=True)
        r_t[:, cols] = z0[:, cols] + r_bed * MMHG_PWDB * 1e6 * total / area
        c[:, cols] = np.asarray(pvc, dtype=float).reshape(n, 1) * (c_bed / MMHG_PWDB / 1e6) * area / total
    terminal = r_t > 0
    parallel = 1.0 / np.where(terminal, 1.0 / np.where(terminal, r_t, 1.0), 0.0).sum(axis=1)
    return r_t * (np.asarray(pvr, dtype=float) / parallel)[:, None], c


def prescribed_cf_pwv(length, inlet_radius, outlet_radius, k1, k2, k3, density):
    """The carotid–femoral PWV (m/s) the database prescribes: the path from the carotid site (half-way along segment
    15) to the femoral one (half-way along 46) by the difference of their distances from the root, travelled at each
    segment's wave speed at its mean radius (the site segments at the radius a quarter of their taper along) (lines
    1891–1910); the database fitted k3 so that this equals the age's cf-PWV of Mattace-Raso et al. 2010 (lines
    1509–1551).  Arrays (n, 116) and (n,)."""
    length, rin, rout = (np.asarray(a, dtype=float) for a in (length, inlet_radius, outlet_radius))
    k1, k2, k3, rho = (np.asarray(a, dtype=float)[:, None] for a in (k1, k2, k3, density))
    speed = wave_speed(0.5 * (rin + rout), k1, k2, k3, rho)

    def site_speed(seg):
        return wave_speed(rin[:, seg] - 0.25 * (rin[:, seg] - rout[:, seg]), k1[:, 0], k2[:, 0], k3[:, 0], rho[:, 0])

    carotid = np.array([0, 1])
    femoral = np.array([1, 2, 14, 18, 27, 28, 35, 37, 39, 41, 42, 44]) - 1
    len_c = length[:, carotid].sum(axis=1) + 0.5 * length[:, 14]
    len_f = length[:, femoral].sum(axis=1) + 0.5 * length[:, 45]
    t_c = (length[:, carotid] / speed[:, carotid]).sum(axis=1) + 0.5 * length[:, 14] / site_speed(14)
    t_f = (length[:, femoral] / speed[:, femoral]).sum(axis=1) + 0.5 * length[:, 45] / site_speed(45)
    return (len_f - len_c) / (t_f - t_c)


def inflows(template_t, template_q, hr, sv, lvet, pft, rfv, *, template_phases):
    """Each subject's aortic inflow over one beat, from the template inflow by the database's phase mapping.

    Parameters
    ----------
    template_t, template_q : (m,)
        The template over one beat (s, m³/s): the bundled baseline inflow, whose upstroke ends at its peak, whose
        ejection ends and backflow starts at ``template_phases[1]`` and whose backflow ends at
        ``template_phases[2]``.
    hr, sv, lvet, pft, rfv : (n,)
        Heart rate (bpm), stroke volume (ml), ejection time (ms), time to peak flow (ms), backflow volume (ml).
    template_phases : (3,)
        The template's peak, end of ejection and end of backflow (s).

    Returns
    -------
    t, q : (n, m + 3)
        Rows from 0 to 60/HR (the knots added on the template's curve).

    Notes
    -----
    ``AorticFlowWave_orig.m`` lines 372–431: the template's upstroke (start to peak) is laid over [0, PFT], its
    downstroke over [PFT, LVET], its backflow over [LVET, (309/282) LVET] (lines 177–179) and diastole, zero, fills
    the rest of the beat 60/HR; then the backflow is scaled to the volume RFV and the forward flow to SV + RFV, so
    the stroke volume is SV.  Here the template is the bundled curve itself, mapped piecewise linearly through those
    knots (the database resamples its own template at 1 kHz; the bundled one is openBF's sampling of it), and the
    volumes are the trapezoidal integrals of the rows' positive and negative parts.
    """
    t0 = np.asarray(template_t, dtype=float)
    q0 = np.asarray(template_q, dtype=float)
    peak, ejection, backflow = (float(x) for x in template_phases)
    knots = np.array([peak, ejection, backflow])
    new = [x for x in knots if not np.any(np.isclose(t0, x, rtol=0.0, atol=1e-12))]
    t0, q0 = np.concatenate([t0, new]), np.concatenate([q0, np.interp(new, t0, q0)])
    order = np.argsort(t0, kind="stable")
    t0, q0 = t0[order], q0[order]
    hr, sv, lvet, pft, rfv = (np.asarray(a, dtype=float).reshape(-1) for a in (hr, sv, lvet, pft, rfv))
    period = 60.0 / hr
    old = np.array([0.0, peak, ejection, backflow, t0[-1]])
    new_knots = np.stack([np.zeros_like(hr), pft * 1e-3, lvet * 1e-3, SYSTOLE_END * lvet * 1e-3, period], axis=1)
    if np.any(np.diff(new_knots, axis=1) <= 0):
        bad = int(np.flatnonzero(np.any(np.diff(new_knots, axis=1) <= 0, axis=1))[0])
        raise LineanalogError(
            f"subject row {bad + 1}: the inflow's phases are out of order (peak at {pft[bad]:g} ms, ejection ending "
            f"at {lvet[bad]:g} ms, backflow at {SYSTOLE_END * lvet[bad]:.4g} ms, beat {1e3 * period[bad]:.4g} ms)")
    # piecewise-linear map of every template time through the knots, all subjects at once
    piece = np.clip(np.searchsorted(old, t0, side="right") - 1, 0, old.size - 2)
    u = (t0 - old[piece]) / (old[piece + 1] - old[piece])
    t = new_knots[:, piece] + u * (new_knots[:, piece + 1] - new_knots[:, piece])
    t[:, 0], t[:, -1] = 0.0, period
    forward, backward = np.where(q0 > 0, q0, 0.0), np.where(q0 < 0, q0, 0.0)
    vol_f = np.trapezoid(np.broadcast_to(forward, t.shape), t, axis=1)
    vol_b = np.trapezoid(np.broadcast_to(backward, t.shape), t, axis=1)
    q = forward * ((sv + rfv) * 1e-6 / vol_f)[:, None] + backward * (-rfv * 1e-6 / vol_b)[:, None]
    return t, q


# --- the subjects -------------------------------------------------------------------------------------------------
@dataclass
class Subjects:
    """The subjects' scalars: ``table`` short name (:data:`CONFIG_COLUMNS` and the variations' SDs, lower case with
    ``_sd``) → (n,) array, in the file's units; ``source`` the files read."""

    table: dict
    source: str = ""

    @property
    def n(self) -> int:
        return int(self.table["subject"].size)

    def rows(self, rows) -> Subjects:
        """The subjects at these positions (a slice or indices, 0-based)."""
        return Subjects({k: v[rows] for k, v in self.table.items()}, self.source)

    def select(self, numbers) -> Subjects:
        """The subjects of these numbers (1-based, as the database numbers them), in the order given."""
        numbers = np.asarray(numbers, dtype=int).reshape(-1)
        index = {int(s): k for k, s in enumerate(self.table["subject"])}
        missing = [int(s) for s in numbers if int(s) not in index]
        if missing:
            raise StudyError(f"no subject {missing[0]} in {self.source} (it has {self.n}: numbers "
                             f"{int(self.table['subject'].min())} to {int(self.table['subject'].max())})",
                             field="subjects")
        rows = np.array([index[int(s)] for s in numbers], dtype=int)
        return Subjects({k: v[rows] for k, v in self.table.items()}, self.source)


def _read_csv(path: Path, what: str):
    import pandas as pd

    try:
        return pd.read_csv(path, skipinitialspace=True, dtype=str, keep_default_na=False)
    except FileNotFoundError:
        raise InputFileError(f"{path}: file not found ({what})") from None
    except (OSError, UnicodeDecodeError, pd.errors.ParserError, pd.errors.EmptyDataError) as error:
        raise InputFileError(f"{path}: cannot be read as a CSV table of {what} ({' '.join(str(error).split())})") \
            from None


def _numbers(frame, column, path, what):
    if column not in frame.columns:
        raise InputFileError(f"{path}: no column '{column}' ({what}); the columns are "
                             f"{', '.join(map(repr, frame.columns))}")
    import pandas as pd

    raw = frame[column]
    values = pd.to_numeric(raw, errors="coerce").to_numpy(dtype=float)
    bad = np.flatnonzero(~np.isfinite(values))
    if bad.size:
        raise InputFileError(f"{path}: row {bad[0] + 2}, column '{column}': expected a number, got "
                             f"{raw.iloc[bad[0]]!r}")
    return values


def read_subjects(configs=None, variations=None) -> Subjects:
    """The subjects of a ``pwdb_model_configs.csv`` table and its ``pwdb_model_variations.csv`` (default: the
    database's, bundled).  Every column of :data:`CONFIG_COLUMNS` must be there with a number in every row (the
    positive ones positive), and every subject must have a row in the variations table; else
    :class:`~lineanalog.errors.InputFileError` naming the file, the row and the column."""
    configs = CONFIGS if configs is None else Path(configs)
    variations = VARIATIONS if variations is None else Path(variations)
    frame = _read_csv(configs, "the database's model configurations")
    if len(frame) == 0:
        raise InputFileError(f"{configs}: no subjects (a header and no rows)")
    table = {short: _numbers(frame, column, configs, "model configurations")
             for short, column in CONFIG_COLUMNS.items()}
    for short in POSITIVE:
        bad = np.flatnonzero(~(table[short] > 0))
        if bad.size:
            raise InputFileError(f"{configs}: row {bad[0] + 2}, column '{CONFIG_COLUMNS[short]}': expected a "
                                 f"positive number, got {table[short][bad[0]]:g}")
    subject = table["subject"]
    if np.any(subject != np.round(subject)) or np.unique(subject).size != subject.size:
        raise InputFileError(f"{configs}: column '{CONFIG_COLUMNS['subject']}': expected distinct whole numbers")
    table["subject"] = subject.astype(int)
    var = _read_csv(variations, "the database's variations")
    numbers = _numbers(var, "SUBJECT NUMBER", variations, "variations").astype(int)
    where = {int(s): k for k, s in enumerate(numbers)}
    missing = [int(s) for s in table["subject"] if int(s) not in where]
    if missing:
        raise InputFileError(f"{variations}: no row for subject {missing[0]} of {configs}")
    rows = np.array([where[int(s)] for s in table["subject"]])
    for column in VARIATION_COLUMNS:
        table[f"{column.lower()}_sd"] = _numbers(var, column, variations, "variations")[rows]
    return Subjects(table, f"{configs}")


# --- the cohort ---------------------------------------------------------------------------------------------------
@dataclass
class Cohort:
    """Every subject's network inputs, computed for all subjects at once by the rules (module notes).

    Attributes
    ----------
    subjects : Subjects
    template : Network
        The bundled ``pwdb-baseline`` network (subject 1), the topology, names and losses of every subject.
    length, inlet_radius, outlet_radius : (n, 116)
        m.
    wave_speed_inlet, wave_speed_outlet : (n, 116)
        m/s.
    resistance, compliance : (n, 116)
        R_T (Pa·s/m³) and C (m³/Pa) of the terminal segments, 0 elsewhere.
    inflow_t, inflow_q : (n, m)
        Each subject's inflow rows (s, m³/s).
    cf_pwv_prescribed : (n,)
        m/s (:func:`prescribed_cf_pwv`).
    seconds : float
        The time the rules took for all of them.
    """

    subjects: Subjects
    template: object
    length: np.ndarray
    inlet_radius: np.ndarray
    outlet_radius: np.ndarray
    wave_speed_inlet: np.ndarray
    wave_speed_outlet: np.ndarray
    resistance: np.ndarray
    compliance: np.ndarray
    inflow_t: np.ndarray
    inflow_q: np.ndarray
    cf_pwv_prescribed: np.ndarray
    seconds: float = 0.0
    _parts: dict = field(default_factory=dict, repr=False)

    @property
    def n(self) -> int:
        return self.subjects.n

    def subset(self, rows) -> Cohort:
        """The cohort of these rows (0-based positions, not subject numbers)."""
        rows = np.asarray(rows, dtype=int)
        arrays = {f.name: getattr(self, f.name)[rows] for f in dataclasses.fields(self)
                  if isinstance(getattr(self, f.name), np.ndarray)}
        table = Subjects({k: v[rows] for k, v in self.subjects.table.items()}, self.subjects.source)
        return dataclasses.replace(self, subjects=table, _parts=self._parts, **arrays)

    def networks(self, rows=None) -> list:
        """The networks of these rows (default all), each the template with the subject's vessels, Windkessels,
        sites and inflow (module notes)."""
        rows = range(self.n) if rows is None else rows
        return [self.network(int(k)) for k in rows]

    def network(self, k: int):
        """The network of row ``k``."""
        from lineanalog.model.boundary import Windkessel
        from lineanalog.model.profiles import Constant, Linear, Product
        from lineanalog.model.vessel import Vessel

        tab = self.subjects.table
        rho, mu = float(tab["density"][k]), float(tab["viscosity"][k])
        k1, k2, k3 = float(tab["k1"][k]), float(tab["k2"][k]), float(tab["k3"][k])
        b0, b1 = float(tab["b0"][k]) * 1e-3, float(tab["b1"][k]) * 1e-5  # to kg/s and kg*m/s
        lengths, rin, rout = self.length[k], self.inlet_radius[k], self.outlet_radius[k]
        # the tables of the tapered segments at once, as transcribe.py computes them one by one
        steps = np.arange(TABLE_POINTS) * (lengths / (TABLE_POINTS - 1))[:, None]
        steps[:, -1] = lengths
        speeds = wave_speed(rin[:, None] + (rout - rin)[:, None] * steps / lengths[:, None], k1, k2, k3, rho)
        r_mid = 0.5 * (rin + rout)
        c_mid = wave_speed(r_mid, k1, k2, k3, rho)
        tau = (b0 + b1 / (2.0 * r_mid)) / (math.sqrt(math.pi) * r_mid * rho * c_mid ** 2)
        uniform_speed = wave_speed(rin, k1, k2, k3, rho)
        coefficients = _pchip_batch(steps, speeds)
        vessels = []
        for j, base in enumerate(self.template.vessels):
            length = float(lengths[j])
            if rin[j] == rout[j]:
                radius = Constant(float(rin[j]), length)
                speed = Constant(float(uniform_speed[j]), length)
            else:
                radius = Linear(float(rin[j]), float(rout[j]), length)
                speed = _table(steps[j], speeds[j], length, (steps[j], coefficients[:, j]))
            area = Product(((radius, 2.0),), math.pi, length)   # A0 = pi r^2, as inputs.area_from_radius
            vessels.append(Vessel(  # every field given: dataclasses.replace would look them up one by one
                base.name, base.proximal, base.distal, length, area, Product(((speed, 2.0), (area, -1.0)), rho, length),
                rho, mu, base.viscous, base.wall, {**base.wall_parameters, "relaxation_time": float(tau[j])},
                dict(base.discretisation), base.stiffness_given_as, base.description))
        p_out = self._parts["p_out_pa"] * float(tab["p_out"][k])
        z0 = rho * self.wave_speed_outlet[k] / (np.pi * rout * rout)
        terminations = {}
        for j in self._parts["terminal_segments"]:
            node = self.template.vessels[j].distal
            r1 = float(z0[j])
            terminations[node] = Windkessel(r1=r1, r2=float(self.resistance[k, j]) - r1,
                                            compliance=float(self.compliance[k, j]), outflow_pressure=p_out)
        sites = {}
        for label, (segment, fraction) in SITES.items():
            if label != "root":
                vessel = vessels[segment - 1]
                sites[label] = (vessel.name, fraction * vessel.length)
        number = int(tab["subject"][k])
        source = dataclasses.replace(self.template.source, inflow=(tuple(self.inflow_t[k].tolist()),
                                                                   tuple(self.inflow_q[k].tolist())),
                                     inflow_origin=f"PWDB subject {number} (the database's inflow rule)")
        return dataclasses.replace(
            self.template, vessels=vessels, terminations=terminations, source=source, density=rho, viscosity=mu,
            sites=sites, title=f"Pulse Wave Database subject {number} (age {tab['age'][k]:g})",
            origin=f"PWDB subject {number}", check_on_init=False)


def _pchip_batch(x, y):
    """The coefficients of :class:`lineanalog.model.profiles.Table`'s PCHIP interpolant (its
    ``_pchip_coefficients``: Fritsch & Butland's derivatives, the limited three-point ends) for many tables at
    once: rows of ``x`` and ``y`` (m, p), p ≥ 3; (4, m, p − 1).  The same arithmetic, element by element, so the
    same bits (``tests/study/test_cohort.py`` compares them)."""
    h = np.diff(x, axis=1)
    slopes = np.diff(y, axis=1) / h
    d = np.empty_like(y)
    w1, w2 = 2.0 * h[:, 1:] + h[:, :-1], h[:, 1:] + 2.0 * h[:, :-1]
    same = np.sign(slopes[:, :-1]) * np.sign(slopes[:, 1:]) > 0
    with np.errstate(divide="ignore", invalid="ignore"):
        d[:, 1:-1] = np.where(same, (w1 + w2) / (w1 / slopes[:, :-1] + w2 / slopes[:, 1:]), 0.0)
    for end, (h0, h1, m0, m1) in ((0, (h[:, 0], h[:, 1], slopes[:, 0], slopes[:, 1])),
                                  (-1, (h[:, -1], h[:, -2], slopes[:, -1], slopes[:, -2]))):
        e = ((2.0 * h0 + h1) * m0 - h0 * m1) / (h0 + h1)
        e = np.where(np.sign(e) != np.sign(m0), 0.0, e)
        e = np.where((np.sign(m0) != np.sign(m1)) & (np.abs(e) > 3.0 * np.abs(m0)), 3.0 * m0, e)
        d[:, end] = e
    excess = (d[:, :-1] + d[:, 1:] - 2.0 * slopes) / h
    return np.array([excess / h, (slopes - d[:, :-1]) / h - excess, d[:, :-1], y[:, :-1]])


def _table(positions, values, length, interpolant):
    """A PCHIP :class:`~lineanalog.model.profiles.Table` with its interpolant already formed (:func:`_pchip_batch`):
    the fields a constructed one has, without forming it again one table at a time."""
    from lineanalog.model.profiles import Table

    table = object.__new__(Table)
    for name, value in (("positions", tuple(positions.tolist())), ("values", tuple(values.tolist())),
                        ("interpolation", "pchip"), ("length", length), ("_interpolant", interpolant)):
        object.__setattr__(table, name, value)
    return table


def _template():
    from lineanalog import examples
    from lineanalog.io.netlist import read_netlist

    network = read_netlist(examples.path(TEMPLATE))
    for j, vessel in enumerate(network.vessels):  # the rules address segments by number: the netlist is in order
        if not vessel.description.startswith(f"PWDB segment {j + 1};"):
            raise LineanalogError(f"{network.origin}: vessel '{vessel.name}' is not PWDB segment {j + 1} "
                                  "(the cohort needs the netlist's vessels in the database's order)")
    return network


def _radii(profile):
    """(inlet, outlet) radius of a vessel of the template (area pi r^2 of a constant or linear radius)."""
    radius = profile.factors[0][0]
    if hasattr(radius, "proximal"):
        return float(radius.proximal), float(radius.distal)
    return float(radius.value), float(radius.value)


def generate(subjects: Subjects | None = None, *, template=None) -> Cohort:
    """The cohort of ``subjects`` (default: all 4,374 of the database), every rule evaluated for all of them at
    once (module notes)."""
    from lineanalog.model import units

    subjects = read_subjects() if subjects is None else subjects
    template = _template() if template is None else template
    started = time.perf_counter()
    tab = subjects.table
    n = subjects.n
    base_length = np.array([v.length for v in template.vessels])
    base_in, base_out = np.array([_radii(v.area) for v in template.vessels]).T
    inlet_node = np.array([int(v.proximal[1:]) for v in template.vessels])
    outlet_node = np.array([int(v.distal[1:]) for v in template.vessels])

    length = np.broadcast_to(base_length, (n, base_length.size)).copy()
    length[:, :2] *= length_scale(tab["age"])[:, None]
    outlets, inlets = enlarged_segments(base_in, base_out, inlet_node, outlet_node)
    scale = diameter_scale(tab["age"], tab["dia_sd"])[:, None]
    rin = np.where(inlets, base_in * scale, base_in)
    rout = np.where(outlets, base_out * scale, base_out)
    k1, k2, k3, rho = (tab[name][:, None] for name in ("k1", "k2", "k3", "density"))
    c_in, c_out = wave_speed(rin, k1, k2, k3, rho), wave_speed(rout, k1, k2, k3, rho)
    z0 = rho * c_out / (np.pi * rout * rout)
    resistance, compliance = windkessels(rout, z0, tab["pvr"], tab["pvc"])
    terminal_nodes = {t for t in template.terminations}
    terminal = [j for j, v in enumerate(template.vessels) if v.distal in terminal_nodes]
    in_beds = sorted(s - 1 for bed in BEDS for s in bed)
    if terminal != in_beds:
        raise LineanalogError(f"{template.origin}: its terminal segments are not the database's 46 vascular-bed "
                              "outlets")
    t0, q0 = (np.asarray(a, dtype=float) for a in template.source.inflow)
    inflow_t, inflow_q = inflows(t0 - t0[0], q0, tab["hr"], tab["sv"], tab["lvet"], tab["pft"], tab["rfv"],
                                 template_phases=TEMPLATE_PHASES)
    pwv = prescribed_cf_pwv(length, rin, rout, tab["k1"], tab["k2"], tab["k3"], tab["density"])
    parts = {"terminal_segments": terminal, "p_out_pa": units.to_si("1 mmHg", "pressure")}
    return Cohort(subjects=subjects, template=template, length=length, inlet_radius=rin, outlet_radius=rout,
                  wave_speed_inlet=c_in, wave_speed_outlet=c_out, resistance=resistance, compliance=compliance,
                  inflow_t=inflow_t, inflow_q=inflow_q, cf_pwv_prescribed=pwv,
                  seconds=time.perf_counter() - started, _parts=parts)


def stratified_subjects(per_age: int, *, seed: int = 0, subjects: Subjects | None = None) -> list:
    """The six baseline subjects (one per age, every property at its age's mean) and ``per_age`` others drawn at
    random (without replacement, NumPy's generator of ``seed``) at each age: subject numbers, sorted."""
    subjects = read_subjects() if subjects is None else subjects
    tab = subjects.table
    sds = np.stack([tab[f"{c.lower()}_sd"] for c in VARIATION_COLUMNS], axis=1)
    baseline = np.all(sds == 0, axis=1)
    rng = np.random.default_rng(seed)
    chosen = set(tab["subject"][baseline].tolist())
    for age in np.unique(tab["age"]):
        pool = tab["subject"][(tab["age"] == age) & ~baseline]
        chosen.update(rng.choice(pool, size=min(per_age, pool.size), replace=False).tolist())
    return sorted(int(s) for s in chosen)


def parse_subjects(text: str) -> list:
    """Subject numbers from ``"1-6,100,4374"`` (ranges inclusive); :class:`~lineanalog.errors.StudyError` else.

    >>> parse_subjects("1-3,10")
    [1, 2, 3, 10]
    """
    numbers = []
    for part in str(text).split(","):
        part = part.strip()
        try:
            if "-" in part:
                a, b = (int(x) for x in part.split("-", 1))
                if b < a:
                    raise ValueError
                numbers.extend(range(a, b + 1))
            else:
                numbers.append(int(part))
        except ValueError:
            raise StudyError(f"'{part}' is not a subject number or a range A-B", field="--subjects") from None
    if len(set(numbers)) != len(numbers):
        raise StudyError("a subject is named twice", field="--subjects")
    return numbers


# --- solving ------------------------------------------------------------------------------------------------------
def _solve_subjects(networks, frequencies, sites, circuits=None):
    """Transfer functions of many networks of one topology at the same frequencies.

    Parameters
    ----------
    networks : list of Network
    frequencies : (nf,)
        Hz (0 first).
    sites : dict
        Label → (vessel name, fraction of its length), the same for every network.
    circuits : list of Circuit, optional
        Each network's circuit (default: its own discretisation's).

    Returns
    -------
    dict
        ``zin`` (n, nf) the input impedance at the source node; ``pressure`` and ``flow`` (n, nf, n_sites) per unit
        flow injected there (Pa and m³/s per m³/s), sites in the order of ``sites``.
    """
    # one lineanalog.solve per network: the reference of the shared-circuit path (solve_shared)
    from lineanalog.frequency.solver import solve
    from lineanalog.time.periodic import flow_driven

    f = np.asarray(frequencies, dtype=float)
    n, ns = len(networks), len(sites)
    zin = np.empty((n, f.size), dtype=complex)
    pressure = np.empty((n, f.size, ns), dtype=complex)
    flow = np.empty((n, f.size, ns), dtype=complex)
    for i, network in enumerate(networks):
        circuit = None if circuits is None else circuits[i]
        solution = solve(flow_driven(network) if circuit is None else circuit.network, f=f, circuit=circuit)
        zin[i] = solution.input_impedance()
        for j, (vessel, fraction) in enumerate(sites.values()):
            s = fraction * network.vessel(vessel).length
            pressure[i, :, j] = solution.pressure(vessel, s)
            flow[i, :, j] = solution.flow(vessel, s)
    return {"zin": zin, "pressure": pressure, "flow": flow}


def cohort_outputs():
    """The outputs of every subject: :class:`~lineanalog.study.outputs.OutputSpec` (name, dims, units)."""
    from lineanalog.study.outputs import OutputSpec

    specs = []
    for label in SITES:
        specs.append(OutputSpec(f"pressure@{label}", "pressure", ("time",), "float", "Pa",
                                f"pressure over one beat at {label}"))
        specs.append(OutputSpec(f"flow@{label}", "flow", ("time",), "float", "m^3/s", f"flow over one beat at {label}"))
    for label in SITES:
        for quantity, long_name in (("systolic", "systolic pressure"), ("diastolic", "diastolic pressure"),
                                    ("mean_pressure", "mean pressure"), ("pulse_pressure", "pulse pressure")):
            specs.append(OutputSpec(f"{quantity}@{label}", "site_index", (), "float", "Pa", f"{long_name} at {label}"))
        if label != "root":
            specs.append(OutputSpec(f"amplification@{label}", "site_index", (), "float", "1",
                                    f"pulse pressure at {label} over the root's"))
    for name, (a, b) in PWV_PATHS.items():
        specs.append(OutputSpec(name, "pwv", (), "float", "m/s", f"foot-to-foot pulse wave velocity {a} to {b}"))
    specs.append(OutputSpec("cf_pwv_prescribed", "network_index", (), "float", "m/s",
                            "carotid-femoral PWV the database prescribes (its k3 fit)"))
    specs.append(OutputSpec("tpr", "network_index", (), "float", "Pa*s/m^3", "total peripheral resistance Z_in(0)"))
    specs.append(OutputSpec("zc", "network_index", (), "float", "Pa*s/m^3",
                            "characteristic impedance, mean |Z_in| over the harmonics in 2-12 Hz"))
    return tuple(specs)


UPSTROKE_GRID = 32
"""Grid points per period of the highest harmonic (at least 512 per beat) on which the series' extrema are found
before they are refined: the grid of :func:`lineanalog.analysis.indices.foot_of_series`."""


def _grid_values(c, n, order=0):
    """d^order/dt^order (per unit beat fraction) of Re Σ_k c_k e^{2πjku} at u = i/n, rows of ``c`` (m, K+1) at once
    (an inverse real FFT: n ≥ 2K + 1)."""
    k = np.arange(c.shape[1])
    spectrum = np.zeros((c.shape[0], n // 2 + 1), dtype=complex)
    spectrum[:, :k.size] = c * (2j * np.pi * k) ** order * (n / 2.0)
    spectrum[:, 0] *= 2.0
    return np.fft.irfft(spectrum, n=n, axis=1)


def _at(c, u, order=0):
    """The same derivative at one beat fraction per row, ``u`` (m,)."""
    k = np.arange(c.shape[1])
    return np.real(np.sum(c * (2j * np.pi * k) ** order * np.exp(2j * np.pi * np.multiply.outer(u, k)), axis=1))


def _refine(c, u, order, step):
    """Two Newton steps on the next derivative from the grid's extremum ``u`` of derivative ``order``; a step that
    would leave the grid point's neighbourhood (a flat extremum) keeps the grid point."""
    x = u.copy()
    for _ in range(2):
        move = _at(c, x, order + 1) / _at(c, x, order + 2)
        move = np.where(np.isfinite(move) & (np.abs(x - move - u) <= step), move, 0.0)
        x = x - move
    return x


def series_indices(c, *, feet=True):
    """Systolic, diastolic and mean pressure and the intersecting-tangent foot of many Fourier series at once.

    Parameters
    ----------
    c : (m, K+1) complex
        Coefficients over one beat (the :class:`~lineanalog.time.transient.Periodic` convention: c_0 the mean), the
        beat taken as 1 (times come out as fractions of it).

    Returns
    -------
    dict of (m,) arrays
        ``systolic``, ``diastolic``, ``mean``; with ``feet`` also ``foot`` (beat fraction).

    Notes
    -----
    The definitions of :func:`~lineanalog.analysis.indices.pressure_indices_of_series` and
    :func:`~lineanalog.analysis.indices.foot_of_series` (the extrema of the series; the tangent at the steepest
    point of the upstroke, from the minimum to the first maximum above half the pulse pressure, meeting the
    horizontal through the minimum), evaluated for all rows together: the extrema on the grid of 32 points per
    period of the highest harmonic, then two Newton steps on the next derivative (those functions use Brent's
    method, one series at a time, about 0.1 s each; both converge to the same stationary point, which
    ``tests/study/test_cohort.py`` checks).
    """
    c = np.asarray(c, dtype=complex)
    m = c.shape[0]
    n = max(512, UPSTROKE_GRID * c.shape[1])
    n += n % 2
    step = 1.0 / n
    values = _grid_values(c, n)
    rows = np.arange(m)
    i_max, i_min = np.argmax(values, axis=1), np.argmin(values, axis=1)
    u_max = _refine(c, i_max * step, 0, step)
    u_min = _refine(c, i_min * step, 0, step)
    high = np.maximum(_at(c, u_max), values[rows, i_max])
    low = np.minimum(_at(c, u_min), values[rows, i_min])
    out = {"systolic": high, "diastolic": low, "mean": c[:, 0].real}
    if not feet:
        return out
    rates = _grid_values(c, n, 1)
    shift = (np.arange(n + 1)[None, :] + i_min[:, None]) % n        # the grid from the minimum, one beat on
    v, r = values[rows[:, None], shift], rates[rows[:, None], shift]
    level = low + 0.5 * (high - low)
    first_above = np.argmax(v >= level[:, None], axis=1)
    index = np.arange(n + 1)[None, :]
    falling = (r <= 0) & (index > first_above[:, None])
    end = np.where(falling.any(axis=1), np.argmax(falling, axis=1), n)
    upstroke = np.where(index <= end[:, None], r, -np.inf)
    j = np.argmax(upstroke, axis=1)
    u_ms = _refine(c, (i_min + j) * step, 1, step)
    slope = _at(c, u_ms, 1)
    grid_slope = r[rows, j]
    better = slope >= grid_slope
    u_ms, slope = np.where(better, u_ms, (i_min + j) * step), np.where(better, slope, grid_slope)
    out["foot"] = (u_ms - (_at(c, u_ms) - low) / slope) % 1.0
    return out


def _outputs_of_group(distances, inflows_k, transfer, frequencies, p_out, fractions, sites):
    """The outputs of a group of subjects from their transfer functions (module notes), all at once.

    ``distances`` (g, sites): each site's distance from the root (m, :func:`lineanalog.analysis.indices.site_distance`);
    ``frequencies`` (g, K + 1): each subject's harmonics (Hz); ``transfer`` as :func:`_solve_subjects` returns it."""
    from lineanalog.analysis import indices as ix

    labels = list(sites)
    frequencies = np.atleast_2d(np.asarray(frequencies, dtype=float))
    period = 1.0 / frequencies[:, 1]
    a = np.stack([w.harmonics for w in inflows_k])                          # (g, K+1)
    pressure = a[:, :, None] * transfer["pressure"]                         # (g, K+1, sites)
    pressure[:, 0, :] += np.asarray(p_out)[:, None]  # every Windkessel drains to the same p_out: the steady state
    flow = a[:, :, None] * transfer["flow"]          # is p_out at every node with no flow
    phase = np.exp(2j * np.pi * np.multiply.outer(fractions, np.arange(a.shape[1])))    # (nt, K+1)
    p_t = np.einsum("tk,gks->gst", phase, pressure).real
    q_t = np.einsum("tk,gks->gst", phase, flow).real
    g, ns = pressure.shape[0], len(labels)
    found = series_indices(pressure.transpose(0, 2, 1).reshape(g * ns, -1))
    found = {key: value.reshape(g, ns) for key, value in found.items()}
    out = {}
    for j, label in enumerate(labels):
        out[f"pressure@{label}"], out[f"flow@{label}"] = p_t[:, j], q_t[:, j]
        out[f"systolic@{label}"], out[f"diastolic@{label}"] = found["systolic"][:, j], found["diastolic"][:, j]
        out[f"mean_pressure@{label}"] = found["mean"][:, j]
        out[f"pulse_pressure@{label}"] = found["systolic"][:, j] - found["diastolic"][:, j]
    root_pp = out["pulse_pressure@root"]
    for label in labels[1:]:
        out[f"amplification@{label}"] = out[f"pulse_pressure@{label}"] / root_pp
    distances = np.asarray(distances, dtype=float)
    for name, (x, y) in PWV_PATHS.items():
        delay = ((found["foot"][:, labels.index(y)] - found["foot"][:, labels.index(x)] + 0.5) % 1.0 - 0.5) * period
        # the database's difference convention (lineanalog.analysis.indices.path_length)
        out[name] = (distances[:, labels.index(y)] - distances[:, labels.index(x)]) / delay
    zin = transfer["zin"]
    out["tpr"] = zin[:, 0].real
    out["zc"] = np.array([ix.characteristic_impedance_frequency(fk, z) for fk, z in zip(frequencies, zin)])
    return out


# --- the batched solve: one topology, every subject's cells as arrays ---------------------------------------------
CELL_CHOICES = ("rule, rule-TOL (0 < TOL < 1), T-N or exact-N (N T or exact cells per segment, N a whole number "
                "≥ 1)")
DEFAULT_CELLS = "rule-0.3"
QUADRATURE_POINTS = 6
"""Gauss–Legendre points per piece of a cell's compliance integral ∫ π r² / (ρ c²) ds (the pieces split at the
wave-speed table's knots, where the PCHIP interpolant is a cubic: r² / c² is then smooth on each piece)."""


def parse_cells(text) -> tuple:
    """(shape, count, tolerance) of a cohort's discretisation, every subject's the same (:class:`SharedCircuit`):

    * ``"rule"``: the tolerance rule's T cells (the template's tolerance, 1e-3) at each segment's most demanding
      subject (:func:`rule_counts`) → ("T", None, None); ``"rule-TOL"`` the same rule at the tolerance TOL;
    * ``"T-N"``, ``"exact-N"``: N T or exact (hyperbolic) cells per segment → (shape, N, None).

    >>> parse_cells("rule"), parse_cells("rule-0.3"), parse_cells("exact-4")
    (('T', None, None), ('T', None, 0.3), ('exact', 4, None))
    """
    text = str(text).strip()
    shape, dash, number = text.partition("-")
    if shape == "rule":
        if not dash:
            return "T", None, None
        try:
            tolerance = float(number)
        except ValueError:
            tolerance = 0.0
        if 0.0 < tolerance < 1.0:
            return "T", None, tolerance
    elif shape in ("exact", "T") and number.isdigit() and int(number) >= 1:
        return shape, int(number), None
    raise StudyError(f"cells must be {CELL_CHOICES}, got {text!r}", field="--cells")


def _gauss_legendre(points: int):
    x, w = np.polynomial.legendre.leggauss(points)
    return 0.5 * (x + 1.0), 0.5 * w


def _speed_tables(cohort_arrays, rows):
    """Each segment's wave-speed table of the subjects ``rows``, as :meth:`Cohort.network` makes it: positions
    (s, 116, 11) and PCHIP coefficients (4, s, 116, 10); uniform segments' speed (s, 116)."""
    length, rin, rout, k1, k2, k3, rho = (a[rows] for a in cohort_arrays)
    steps = np.arange(TABLE_POINTS) * (length / (TABLE_POINTS - 1))[..., None]
    steps[..., -1] = length
    speeds = wave_speed(rin[..., None] + (rout - rin)[..., None] * steps / length[..., None], k1[:, None, None],
                        k2[:, None, None], k3[:, None, None], rho[:, None, None])
    s, nv = length.shape
    coefficients = _pchip_batch(steps.reshape(s * nv, -1), speeds.reshape(s * nv, -1)).reshape(4, s, nv, -1)
    return steps, coefficients, wave_speed(rin, k1[:, None], k2[:, None], k3[:, None], rho[:, None])


@dataclass
class SharedCircuit:
    """The one circuit topology every subject of a cohort shares (module notes), and where each subject's values go.

    Attributes
    ----------
    cells : str
        The discretisation (:func:`parse_cells`).
    counts : (116,) int
        Cells per segment.
    circuit, plan :
        The template's circuit with these counts (its values are subject 1's) and its
        :class:`~lineanalog.frequency.loops.LoopPlan` (the spanning tree, chords and tables' maps).
    """

    cells: str
    shape: str
    counts: np.ndarray
    circuit: object
    plan: object
    cell_vessel: np.ndarray
    cell_lower: np.ndarray       # cell edges and T mid-points as fractions of the segment's length
    cell_upper: np.ndarray
    pieces: tuple                # (cell, lower, upper fraction, table piece) of the compliance quadrature
    series: tuple                # (branch, cell, kind 0 template weight / 1 T left / 2 T right, weight)
    shunt: tuple                 # (node, cell, weight)
    voigt: tuple                 # (ptr over positions, term of each shunt entry, vessel of each term)
    sites: dict                  # label -> (p nodes i0, i1, weight; flow samples j0, j1, weight)
    samples: tuple               # the flow samples used: (branch, node, weight, cell)
    source_sample: int
    path: np.ndarray             # (sites, 116): site distance = path @ lengths
    tiny: float
    limit: float

    @property
    def n_cells(self) -> int:
        return int(self.cell_vessel.size)


def rule_counts(cohort: Cohort, harmonics: int, tolerance: float | None = None) -> np.ndarray:
    """The tolerance rule's T-cell counts (the template's rule, its tolerance and minimum) at each segment's most
    demanding subject of ``cohort``: the largest over the subjects of the T law of
    :func:`~lineanalog.circuit.cells.cells_for_tolerance`, φ²/8 + φ³/24 + B, so each segment has at least the cells
    the library's rule (:func:`~lineanalog.circuit.cells.cell_counts`) gives it in every subject's own network
    (:meth:`Cohort.network`, at the subject's highest harmonic; ``tests/study/test_cohort_rule.py``).

    φ = ω_max T λ with T the subject's transit time ∫ ds / c (its wave-speed table, :data:`QUADRATURE_POINTS` per
    piece), ω_max its highest harmonic and λ ≥ 1 its loss factor there
    (:func:`lineanalog.circuit.cells.electrical_lengths`); B the T cells' centre-node term on a viscous taper
    (:func:`lineanalog.circuit.cells.t_node_coefficients`).  Both by the library's own laws on each subject's
    profiles (:func:`_wave_factors`): B grows as the wall stiffens and depends on the subject's f_max and relaxation
    times, λ on its f_max and radii, so no one subject bounds them.  Subjects with the same inputs (the database's
    grid repeats them: SV, LVET and MBP change neither φ nor B) are evaluated once."""
    from lineanalog.circuit.cells import LAW_SAFETY, second_order_law

    rule = cohort.template.discretisation
    tab = cohort.subjects.table
    f_max = harmonics * tab["hr"] / 60.0
    x, w = _gauss_legendre(QUADRATURE_POINTS)
    arrays = (cohort.length, cohort.inlet_radius, cohort.outlet_radius, tab["k1"], tab["k2"], tab["k3"],
              tab["density"])
    # every input of a subject's φ and B
    inputs = np.column_stack([f_max, tab["density"], tab["viscosity"], tab["k1"], tab["k2"], tab["k3"], tab["b0"],
                              tab["b1"], cohort.length, cohort.inlet_radius, cohort.outlet_radius])
    _, distinct = np.unique(inputs, axis=0, return_index=True)
    law = np.zeros(cohort.length.shape[1])
    # 256 subjects at a time, each at its own f_max and blood (the laws take one value per row: a design whose
    # subjects all differ in heart rate had taken one evaluation each, ~2 ms a subject against 1.4–1.7)
    for start in range(0, distinct.size, 256):
        rows = distinct[start:start + 256]
        steps, coefficients, uniform_speed = _speed_tables(arrays, rows)
        h = np.diff(steps, axis=-1)                                       # (s, 116, 10)
        t = h[..., None] * x                                              # (s, 116, 10, G)
        c = coefficients[..., None]
        speed = c[3] + t * (c[2] + t * (c[1] + t * c[0]))
        transit = np.sum(h * np.sum(w / speed, axis=-1), axis=-1)         # (s, 116)
        lam, node = _wave_factors(cohort, rows, f_max[rows], steps, coefficients, uniform_speed)
        phi = 2 * np.pi * f_max[rows, None] * transit * lam
        law = np.maximum(law, np.max(second_order_law(phi, node), axis=0))
    budget = (rule.tolerance if tolerance is None else tolerance) / LAW_SAFETY
    n = np.sqrt(law / budget)
    # the least whole count ≥ n: the library rounds its own n as ceil(n − 1e-9) (1e-9 absorbs a whole n's
    # rounding), but this n comes from another quadrature of T (a few ulp apart), so no epsilon here: a count
    # that leans one way leans up, and every subject's own count stays covered
    return np.maximum(rule.min_cells, np.ceil(n)).astype(np.int64)


def _wave_factors(cohort: Cohort, rows, f_max, steps, coefficients, uniform_speed):
    """(λ, B) of every segment of the subjects ``rows``, at ``f_max`` (s,), each subject's highest harmonic, and
    each subject's density and viscosity: (s, 116) each.  λ ≥ 1 is
    :func:`~lineanalog.circuit.cells.electrical_lengths`' loss factor (``cells._loss_factors``)
    and B :func:`~lineanalog.circuit.cells.t_node_coefficients` of T cells (``cells._node_law``), the library's
    own laws per group of vessels, on the profiles :meth:`Cohort.network` gives each subject at
    ``cells._wave_laws``'s 33 points k l/32, evaluated as the profiles' own ``evaluate`` does (radius linear,
    A = π r², E = ρ c² / A with c the PCHIP of the wave-speed table: ``steps``, ``coefficients`` and
    ``uniform_speed`` of :func:`_speed_tables`), the relaxation time of :func:`_relaxation_times`.  Lossless
    segments have λ = 1, uniform ones and those without viscous losses B = 0, as there."""
    from lineanalog.circuit.cells import _loss_factors, _node_law

    tab = cohort.subjects.table
    density, viscosity = tab["density"][rows], tab["viscosity"][rows]
    f_max = np.broadcast_to(np.asarray(f_max, dtype=float), density.shape)
    length, rin, rout = cohort.length[rows], cohort.inlet_radius[rows], cohort.outlet_radius[rows]
    points = 33
    s = np.arange(points) * (length / (points - 1))[..., None]               # (s, 116, 33)
    s[..., -1] = length
    radius = rin[..., None] + (rout - rin)[..., None] * (s / length[..., None])
    area = np.pi * radius ** 2.0
    tapered = rin != rout
    # Table.evaluate's piece: searchsorted(knots, s, "right") − 1 clipped to the pieces = the inner knots ≤ s
    piece = np.sum(steps[..., 1:-1, None] <= s[..., None, :], axis=-2)
    t = s - np.take_along_axis(steps, piece, axis=-1)
    c = np.take_along_axis(coefficients, piece[None], axis=-1)
    speed = np.where(tapered[..., None], c[3] + t * (c[2] + t * (c[1] + t * c[0])), uniform_speed[..., None])
    stiffness = density[:, None, None] * speed ** 2.0 * area ** -1.0
    tau = _relaxation_times(tab, rows, rin, rout)
    lam, node = np.ones(length.shape), np.zeros(length.shape)
    groups: dict = {}
    for j, vessel in enumerate(cohort.template.vessels):  # (Cohort.network puts a relaxation time in every wall)
        if not vessel.is_lossless:
            names = tuple(sorted({*vessel.wall_parameters, "relaxation_time"}))
            groups.setdefault((vessel.viscous, vessel.wall, names), []).append(j)
    omega = 2.0 * np.pi * f_max
    # one f_max and blood for all the rows (the database's grid repeats them): the laws' forms for one value,
    # which evaluate z' once per distinct area; else each row at its own
    shared = all(np.ptp(v) == 0 for v in (density, viscosity, f_max))
    for (viscous, wall, names), members in groups.items():
        members = np.asarray(members)
        parameters = {name: np.repeat((tau[:, members] if name == "relaxation_time" else np.broadcast_to(
            [float(cohort.template.vessels[i].wall_parameters[name]) for i in members], tau[:, members].shape)
        )[..., None], points, axis=-1) for name in names}
        shape = (-1, points)
        each = ((float(v[0]) if shared else np.repeat(v, members.size))  # per (subject, segment) row
                for v in (density, viscosity, omega))
        lam[:, members] = _loss_factors(viscous, wall, *each, area[:, members].reshape(shape),
                                        stiffness[:, members].reshape(shape),
                                        {n: v.reshape(shape) for n, v in parameters.items()}).reshape(
                                            len(rows), members.size)
        chosen = np.nonzero(tapered[:, members] & (np.ptp(area[:, members], axis=-1) > 0))
        if viscous == "none" or not chosen[0].size:
            continue
        j = members[chosen[1]]
        subject = chosen[0]
        each = (float(v[0]) if shared else v[subject] for v in (density, viscosity, f_max))
        node[subject, j] = _node_law(viscous, wall, *each, length[subject, j], area[subject, j],
                                     stiffness[subject, j], {n: v[chosen] for n, v in parameters.items()})
    return lam, node


def _relaxation_times(tab, rows, rin, rout) -> np.ndarray:
    """Each segment's Voigt relaxation time of the subjects ``rows`` (radii ``rin``, ``rout``: (s, 116)) at its
    mid-length radius, as :meth:`Cohort.network` forms it."""
    rho = tab["density"][rows][:, None]
    k1, k2, k3 = (tab[name][rows][:, None] for name in ("k1", "k2", "k3"))
    b0, b1 = tab["b0"][rows][:, None] * 1e-3, tab["b1"][rows][:, None] * 1e-5
    r_mid = 0.5 * (rin + rout)
    c_mid = wave_speed(r_mid, k1, k2, k3, rho)
    return (b0 + b1 / (2.0 * r_mid)) / (math.sqrt(math.pi) * r_mid * rho * c_mid ** 2)


def shared_circuit(template, cells: str, counts) -> SharedCircuit:
    """The :class:`SharedCircuit` of ``template`` with ``counts`` cells per segment of the shape ``cells`` asks."""
    from lineanalog.analysis.indices import _root_path
    from lineanalog.circuit.cells import build_circuit
    from lineanalog.frequency.loops import loop_plan
    from lineanalog.frequency.residual import TINY, loop_limit, loop_terms
    from lineanalog.model.network import CELL_SHAPES
    from lineanalog.time.periodic import flow_driven

    shape, _, _ = parse_cells(cells)
    counts = np.asarray(counts, dtype=np.int64)
    odd = [v.name for v in template.vessels if v.viscous != "poiseuille" or v.wall != "voigt"]
    if odd:  # cell_values forms Poiseuille resistances and solve_shared Voigt shunts: the database's models
        raise LineanalogError(f"{template.origin}: vessel '{odd[0]}' is not a Poiseuille vessel with a Voigt wall "
                              "(the cohort's shared circuit forms those only)")
    network = flow_driven(template)
    circuit = build_circuit(network, shape=shape, counts=[int(c) for c in counts], warn_cutoff=False)
    plan = loop_plan(circuit)
    if plan is None:  # pragma: no cover - the template is connected
        raise LineanalogError(f"{template.origin}: the network is not connected")
    if plan.tabulated.size != (0 if shape == "T" else circuit.n_cells):  # pragma: no cover - element_layout's split
        raise AssertionError("T cells of Voigt walls are formed in the kernel's loop, exact cells tabulated")
    nv = len(template.vessels)
    owner = circuit.cell_vessel
    lengths = np.array([v.length for v in template.vessels])
    starts = np.cumsum(counts) - counts
    k = np.arange(owner.size) - starts[owner]
    lower, upper = k / counts[owner], (k + 1) / counts[owner]
    # the compliance quadrature's pieces: the cells cut at the table's knots (fractions j / 10)
    pieces = []
    for j in range(nv):
        cuts = np.union1d(np.arange(counts[j] + 1) / counts[j], np.arange(TABLE_POINTS) / (TABLE_POINTS - 1))
        mid = 0.5 * (cuts[:-1] + cuts[1:])
        pieces.append((starts[j] + np.minimum((mid * counts[j]).astype(np.int64), counts[j] - 1), cuts[:-1],
                       cuts[1:], np.minimum((mid * (TABLE_POINTS - 1)).astype(np.int64), TABLE_POINTS - 2)))
    pieces = tuple(np.concatenate(p) for p in zip(*pieces))
    series = circuit.series_map.tocoo()
    kind = np.zeros(series.nnz, dtype=np.int64)
    is_t = circuit.cell_shape == CELL_SHAPES.index("T")
    first = np.full(circuit.n_cells, np.iinfo(np.int64).max)
    np.minimum.at(first, series.col, series.row)
    kind[is_t[series.col]] = np.where(series.row[is_t[series.col]] == first[series.col[is_t[series.col]]], 1, 2)
    shunt = circuit.shunt_map.tocoo()
    # Voigt terms: one per (position, segment), the kernel's sum Σ jω c / (1 + jω τ) over them
    position = plan.position[shunt.row]
    keys, term = np.unique(np.stack([position, owner[shunt.col]]), axis=1, return_inverse=True)
    ptr = np.zeros(circuit.n_nodes + 1, dtype=np.int64)
    ptr[1:] = np.cumsum(np.bincount(keys[0], minlength=circuit.n_nodes))
    # sites: the two nodes (pressure) and flow samples either side, weights as Solution's linear interpolation
    sample_list, sites = [], {}

    def sample(j):
        sample_list.append(j)
        return len(sample_list) - 1

    source_vessel, = [i for i, v in enumerate(template.vessels) if v.proximal == template.source.node]
    source_sample = sample(circuit.layouts[source_vessel].flow_samples.start)
    path = np.zeros((len(SITES), nv))
    for i, (label, (segment, fraction)) in enumerate(SITES.items()):
        layout = circuit.layouts[segment - 1]
        x = fraction * lengths[segment - 1]
        where = []
        for positions, nodes, pick in ((layout.pressure_positions, layout.pressure_nodes, lambda n: n),
                                       (layout.flow_positions, np.arange(layout.flow_samples.start,
                                                                         layout.flow_samples.stop), sample)):
            m = int(np.clip(np.searchsorted(positions, x, side="right") - 1, 0, positions.size - 2))
            weight = (x - positions[m]) / (positions[m + 1] - positions[m])
            where += [pick(int(nodes[m])), pick(int(nodes[m + 1])), float(weight)]
        sites[label] = tuple(where)
        vessel = template.vessels[segment - 1]
        for name, covered in _root_path(template, vessel.name, x):
            j = template.vessel_index(name)
            path[i, j] += 1.0 if j != segment - 1 else covered / lengths[j]
    samples = np.array(sample_list)
    samples = (circuit.sample_branch[samples], circuit.sample_node[samples], circuit.sample_weight[samples],
               circuit.sample_cell[samples])
    return SharedCircuit(cells=cells, shape=shape, counts=counts, circuit=circuit, plan=plan, cell_vessel=owner,
                         cell_lower=lower, cell_upper=upper, pieces=pieces,
                         series=(series.row, series.col, kind, series.data), shunt=(shunt.row, shunt.col, shunt.data),
                         voigt=(ptr, term, keys[1]), sites=sites, samples=samples, source_sample=source_sample,
                         path=path, tiny=loop_terms(circuit, plan.n_chords) * TINY,
                         limit=loop_limit(circuit, plan.n_chords))


def cell_values(shared: SharedCircuit, cohort: Cohort, rows) -> dict:
    """Every cell's R, L, C (and a T cell's left share of L) and each segment's Voigt τ of the subjects ``rows``:
    arrays (s, cells) and (s, 116), from the rules' arrays, for all of them at once.

    The integrals of :func:`~lineanalog.circuit.cells.build_circuit` on the subjects' profiles (radius linear
    along a segment, area π r², the wave speed the PCHIP of its table): L = ρ ∫ ds / A = ρ Δs / (π r_a r_b),
    R = 8 π μ ∫ ds / A² = (8 μ / π) Δs (r_a² + r_a r_b + r_b²) / (3 r_a³ r_b³), both in closed form, and
    C = ∫ A / (ρ c²) ds by Gauss–Legendre on pieces where the table is one cubic."""
    tab = cohort.subjects.table
    length, rin, rout = cohort.length[rows], cohort.inlet_radius[rows], cohort.outlet_radius[rows]
    rho, mu = tab["density"][rows][:, None], tab["viscosity"][rows][:, None]
    v = shared.cell_vessel
    lv, r0, dr = length[:, v], rin[:, v], (rout - rin)[:, v]
    a, b = shared.cell_lower, shared.cell_upper

    def radius(fraction):
        return r0 + dr * fraction

    def inverse_area(lo, hi):  # ∫ ds / (π r²)
        return (hi - lo) * lv / (np.pi * radius(lo) * radius(hi))

    ra, rb = radius(a), radius(b)
    inertance = rho * inverse_area(a, b)
    left = inverse_area(a, 0.5 * (a + b)) / inverse_area(a, b)
    resistance = (8.0 * mu / np.pi) * (b - a) * lv * (ra * ra + ra * rb + rb * rb) / (3.0 * ra ** 3 * rb ** 3)
    arrays = (cohort.length, cohort.inlet_radius, cohort.outlet_radius, tab["k1"], tab["k2"], tab["k3"],
              tab["density"])
    steps, coefficients, uniform_speed = _speed_tables(arrays, rows)
    cell, lo, hi, piece = shared.pieces
    pv = v[cell]
    x, w = _gauss_legendre(QUADRATURE_POINTS)
    fraction = lo[:, None] + (hi - lo)[:, None] * x                        # (pieces, G)
    s_len = length[:, pv]
    position = fraction * s_len[..., None]                                # (s, pieces, G)
    t = position - np.take_along_axis(steps[:, pv], np.broadcast_to(piece, (s_len.shape[0], piece.size))[..., None],
                                      axis=2)
    c = coefficients[:, :, pv, piece][..., None]                          # (4, s, pieces, 1)
    speed = c[3] + t * (c[2] + t * (c[1] + t * c[0]))
    tapered = (rin != rout)[:, pv]
    speed = np.where(tapered[..., None], speed, uniform_speed[:, pv][..., None])
    r = rin[:, pv][..., None] + (rout - rin)[:, pv][..., None] * fraction
    integrand = np.pi * r * r / (rho[..., None] * speed * speed)
    part = np.sum(integrand * w, axis=-1) * (hi - lo) * s_len             # (s, pieces)
    compliance = np.zeros_like(inertance)
    for k in range(part.shape[0]):
        compliance[k] = np.bincount(cell, weights=part[k], minlength=shared.n_cells)
    tau = _relaxation_times(tab, rows, rin, rout)  # at each segment's mid-length radius, as Cohort.network
    z0 = rho * cohort.wave_speed_outlet[rows] / (np.pi * rout * rout)
    return {"R": resistance, "L": inertance, "C": compliance, "left": left, "tau": tau, "z0": z0,
            "rt": cohort.resistance[rows], "ct": cohort.compliance[rows]}


def _windkessel_columns(template):
    """The segment (0-based) of each termination, in the template's termination order (the plan's columns)."""
    by_node = {v.distal: j for j, v in enumerate(template.vessels)}
    return np.array([by_node[node] for node in template.terminations], dtype=np.int64)


def solve_shared(shared: SharedCircuit, cohort: Cohort, values: dict, k: int, frequencies, kernel, work=None):
    """Subject ``k``'s transfer functions on the shared circuit by the compiled loop kernel
    (:func:`lineanalog.frequency.kernels.loop_solve`, the kernel :func:`lineanalog.frequency.loops.compiled_loops`
    runs, on one thread), its element values formed from ``values`` (:func:`cell_values`, row ``k``) into the
    plan's layout: affine R, L summed per branch, the T cells' Voigt shunts as the kernel's per-node terms, and the
    exact cells' hyperbolic values and the Windkessels' admittances tabulated per frequency (the tables of
    :func:`lineanalog.frequency.compiled_tree._plan_tables`, of these values).  Every row of the nodal equations is
    checked as the kernel substitutes back (:func:`lineanalog.frequency.loops.check_loops`: one SolveError).

    Returns
    -------
    zin : (nf,) complex
    pressure, flow : (nf, sites) complex, per unit inflow.
    """
    from lineanalog.frequency.loops import check_loops, loop_scratch

    plan, circuit = shared.plan, shared.circuit
    f = np.asarray(frequencies, dtype=float)
    omega = 2.0 * np.pi * f
    nf = f.size
    R, L, C, left = values["R"][k], values["L"][k], values["C"][k], values["left"][k]
    tau = values["tau"][k]
    row, col, kind, weight = shared.series
    w = np.where(kind == 1, left[col], np.where(kind == 2, 1.0 - left[col], weight))
    nb, n = circuit.n_branches, circuit.n_nodes
    if shared.shape == "T":   # affine series, Voigt shunts in the kernel's loop
        r_branch = np.bincount(row, weights=w * R[col], minlength=nb)
        l_branch = np.bincount(row, weights=w * L[col], minlength=nb)
        node, scol, sweight = shared.shunt
        ptr, term, term_vessel = shared.voigt
        voigt_c = np.bincount(term, weights=sweight * C[scol], minlength=term_vessel.size)
        voigt_tau = np.ascontiguousarray(tau[term_vessel])
        voigt_ptr = ptr
        xz = np.zeros((nf, 0), dtype=complex)
        extra_y = None
        cell_shunt = None
    else:                     # exact cells: everything tabulated
        r_branch = l_branch = np.zeros(nb)
        voigt_ptr, voigt_c, voigt_tau = np.zeros(n + 1, dtype=np.int64), np.zeros(0), np.zeros(0)
        z = R + 1j * omega[:, None] * L
        y = 1j * omega[:, None] * C / (1.0 + 1j * omega[:, None] * tau[shared.cell_vessel])
        # z sinh(γ)/γ and y tanh(γ/2)/(γ/2) (lineanalog.circuit.cells' exact cell) from one e^{-γ} - 1, which
        # has no cancellation at small γ: sinh γ = -m (2 + m) / (2 (1 + m)), tanh(γ/2) = -m / (2 + m), m = e^{-γ} - 1
        gamma = np.sqrt(z * y)
        zero = gamma == 0   # ω = 0: y = 0, both factors 1
        g = np.where(zero, 1.0, gamma)
        m = np.expm1(-g)
        two = 2.0 + m
        cell_series = np.where(zero, z, z * (-m * two / (2.0 * (1.0 + m) * g)))
        cell_shunt = np.where(zero, y, y * (-2.0 * m / (two * g)))
        xz = np.ascontiguousarray((plan.z_extra @ cell_series[:, plan.tabulated].T).T)
        extra_y = (plan.y_extra @ cell_shunt[:, plan.tabulated].T).T
    positions = plan.branch[1:]
    r_pos, l_pos = np.zeros(n), np.zeros(n)
    r_pos[1:], l_pos[1:] = r_branch[positions], l_branch[positions]
    # the Windkessels: 1 / (R1 + R2 / (1 + jω R2 C)) in the real form of lineanalog.frequency.assembly._boundary
    j = _windkessel_columns(cohort.template)
    r1 = values["z0"][k, j]
    r2 = values["rt"][k, j] - r1
    c = values["ct"][k, j]
    total, tau1, tau2 = r1 + r2, r1 * r2 * c, r2 * c
    w2 = (omega * omega)[:, None]
    denominator = total * total + w2 * (tau1 * tau1)
    xy = np.zeros((nf, plan.ky), dtype=complex)
    xy[:, :j.size] = ((total + w2 * (tau1 * tau2)) + 1j * (omega[:, None] * (r2 * r2 * c))) / denominator
    if extra_y is not None:
        xy += extra_y
    root_a = np.ones(nf, dtype=complex)   # the unit inflow
    root_b = np.zeros(nf, dtype=complex)
    if work is None or work[0].shape != (nf, n):
        work = (np.empty((nf, n), dtype=complex), np.empty((nf, nb), dtype=complex))
    p, q = work
    status = np.zeros(nf, dtype=np.int8)
    eta, bad_row = np.zeros(nf), np.zeros(nf, dtype=np.int64)
    kernel.loop_solve(0, nf, omega, r_pos, l_pos, plan.C * 0.0, voigt_ptr, voigt_c, voigt_tau, plan.ppos, plan.zcol,
                      xz, plan.ycol, xy, plan.is_open, plan.anc, plan.anc_pos, plan.chord_from, plan.chord_to,
                      r_branch[plan.chords], l_branch[plan.chords], plan.chord_zcol, 0, root_a, root_b, plan.order,
                      plan.branch, plan.sign, plan.chords, plan.last_child, plan.leaf, shared.tiny, shared.limit,
                      True, True, p, q, status, eta, bad_row, loop_scratch(kernel, plan, True, True)[0])
    if np.any(status):
        raise SolveError(f"the loop kernel declined {int(np.count_nonzero(status))} of the frequencies (a zero "
                         f"pivot), first {f[np.flatnonzero(status)[0]]:g} Hz")
    check_loops(circuit, plan, f, eta, bad_row)
    branch, node, sw, scell = shared.samples
    flows = q[:, branch]
    shunted = node >= 0
    if np.any(shunted):
        flows[:, shunted] += sw[shunted] * cell_shunt[:, scell[shunted]] * p[:, node[shunted]]
    zin = p[:, plan.order[0]] / flows[:, shared.source_sample]
    ns = len(shared.sites)
    pressure, flow = np.empty((nf, ns), dtype=complex), np.empty((nf, ns), dtype=complex)
    for i, (i0, i1, wp, j0, j1, wq) in enumerate(shared.sites.values()):
        pressure[:, i] = p[:, i0] + wp * (p[:, i1] - p[:, i0])
        flow[:, i] = flows[:, j0] + wq * (flows[:, j1] - flows[:, j0])
    return zin, pressure, flow


# --- the store's plan -----------------------------------------------------------------------------------------------
@dataclass(frozen=True)
class _Coordinate:
    """A subject's input as a coordinate of the results (the store's parameter interface)."""

    name: str
    dimension: str
    text: str
    path: tuple = ()
    default_apply: str = "value"

    def describe(self) -> str:
        return self.text


_COORDINATES = (("subject", "dimensionless", "PWDB subject number"), ("age", "dimensionless", "age in years"),
                ("hr", "frequency", "heart rate"), ("sv", "volume", "stroke volume"),
                ("lvet", "time", "left-ventricular ejection time"), ("pvr", "resistance", "peripheral resistance"),
                ("pvc", "dimensionless", "peripheral compliance scale"), ("k3", "stiffness", "k3 of the stiffness law"),
                ("mbp", "pressure", "target mean pressure"), *((f"{c.lower()}_sd", "dimensionless",
                                                               f"{c} variation (SD)") for c in VARIATION_COLUMNS))


def _coordinate_values(subjects: Subjects) -> np.ndarray:
    """The coordinates' values per subject in SI (age in years; hr in Hz; sv m³; lvet s; k3 Pa·... as CGS × 0.1)."""
    tab = subjects.table
    from lineanalog.model import units

    si = {"subject": tab["subject"].astype(float), "age": tab["age"], "hr": tab["hr"] / 60.0, "sv": tab["sv"] * 1e-6,
          "lvet": tab["lvet"] * 1e-3, "pvr": tab["pvr"], "pvc": tab["pvc"], "k3": tab["k3"] * 0.1,
          "mbp": tab["mbp"] * units.to_si("1 mmHg", "pressure")}
    for c in VARIATION_COLUMNS:
        si[f"{c.lower()}_sd"] = tab[f"{c.lower()}_sd"]
    return np.stack([np.asarray(si[name], dtype=float) for name, _, _ in _COORDINATES], axis=1)


@dataclass
class CohortPlan(ChunkedPlan):
    """What a worker needs for the cohort's chunks, and what the study store reads (its plan interface): the
    subjects' table, the template and the discretisation (``cells``, ``counts`` per segment), not the rules' arrays
    or circuits — each chunk evaluates the rules for its own rows (82 µs a subject) and each process builds the
    shared circuit once (:func:`shared_circuit`), so what every worker is sent grows by 25 numbers a subject.
    The chunk arithmetic is the runner's (:class:`~lineanalog.study.runner.ChunkedPlan`)."""

    subjects: Subjects
    template: object
    harmonics: int
    samples: int
    chunk_size: int
    outputs: tuple
    parameters: tuple
    values: np.ndarray
    times: np.ndarray
    cells: str = DEFAULT_CELLS
    counts: tuple = ()
    frequencies: np.ndarray = field(default_factory=lambda: np.zeros(0))
    targets: dict = field(default_factory=dict)
    title: str = "Pulse Wave Database cohort (Charlton et al. 2019)"
    netlist: str = TEMPLATE
    inflow_label: str = "each subject's own (the database's inflow rule on the bundled baseline inflow)"
    source: str | None = None
    fingerprint: str = ""
    description: dict = field(default_factory=dict)
    sampling: object = None


def subjects_per_chunk(n: int) -> int:
    """The default chunk of a cohort of ``n`` subjects: ⌈n / 16⌉ subjects, between 1 and 512 (274 for the whole
    cohort).  A chunk's store write costs about as much whatever its size (one write per output variable, ~100 of
    them: ``docs/cohort/scaling.md``), so chunks are made large enough for it to be a small part of their work;
    16 keep two workers busy to the end.  (A study's variants, whose chunks are smaller and written with fewer
    variables, are chunked by :func:`lineanalog.study.runner.variants_per_chunk`.)"""
    return max(1, min(512, math.ceil(n / 16)))


def __getattr__(name: str):
    """``default_chunk_size``, the earlier name of :func:`subjects_per_chunk`: it still works, with a
    DeprecationWarning, until 0.3 (:data:`lineanalog._moved.RENAMED`)."""
    return renamed(__name__, name)


class _Varying:
    """Marks the heart rate as varying from subject to subject, so the store labels ``time`` a beat fraction."""

    kind, field = "source", "heart_rate"


def _plan(subjects: Subjects, template, *, harmonics: int, samples: int, chunk_size: int | None,
          cells: str = DEFAULT_CELLS, population: Subjects | None = None) -> CohortPlan:
    from types import SimpleNamespace

    if not (isinstance(harmonics, int) and harmonics >= 1):
        raise StudyError(f"harmonics must be a positive whole number, got {harmonics!r}", field="--harmonics")
    if not (isinstance(samples, int) and samples >= 2):
        raise StudyError(f"samples must be a whole number of at least 2, got {samples!r}", field="--samples")
    size = int(chunk_size or subjects_per_chunk(subjects.n))
    if size < 1:
        raise StudyError(f"chunk size must be at least 1, got {chunk_size}", field="--chunk-size")
    shape, count, tolerance = parse_cells(cells)
    if count is None:   # the rule at each segment's most demanding subject of this table
        counts = rule_counts(generate(population or subjects, template=template), harmonics, tolerance)
    else:
        counts = np.full(len(template.vessels), count, dtype=np.int64)
    outputs = cohort_outputs()
    params = tuple(_Coordinate(name, dim, text) for name, dim, text in _COORDINATES)
    values = _coordinate_values(subjects)
    times = np.linspace(0.0, 1.0, samples + 1)
    description = {"title": "Pulse Wave Database cohort", "netlist": TEMPLATE, "subjects": subjects.source,
                   "harmonics": harmonics, "samples": samples, "sites": {k: list(v) for k, v in SITES.items()},
                   "cells": cells, "cell_shape": shape, "cell_counts": [int(c) for c in counts],
                   "cells_total": int(np.sum(counts)),
                   "outputs": [s.name for s in outputs]}
    sampling = SimpleNamespace(method="rows", samples=subjects.n, seed=0, second_order=False,
                               file=subjects.source)
    plan = CohortPlan(subjects=subjects, template=template, harmonics=harmonics, samples=samples, chunk_size=size,
                      outputs=outputs, parameters=params, values=values, times=times, cells=cells,
                      counts=tuple(int(c) for c in counts), targets={"heart_rate": [_Varying()]},
                      description=description, sampling=sampling)
    h = hashlib.sha256()   # what decides the results: the subjects' table, the template, the settings
    for name in sorted(subjects.table):
        h.update(name.encode() + np.ascontiguousarray(subjects.table[name], dtype=float).tobytes())
    h.update(repr((template.vessels, template.terminations, template.source, template.discretisation)).encode())
    h.update(json.dumps(description, sort_keys=True).encode())
    plan.fingerprint = h.hexdigest()
    return plan


@dataclass
class _Chunk:
    """A chunk's results (the store's ChunkResult interface) and where its time went; ``written``: the worker
    wrote them into the store itself (``arrays`` then empty)."""

    index: int
    start: int
    stop: int
    arrays: dict
    status: np.ndarray
    message: list
    seconds: float = 0.0
    rules: float = 0.0
    generation: float = 0.0
    solve: float = 0.0
    post: float = 0.0
    write: float = 0.0
    cpu: float = 0.0
    failed: int = 0
    written: bool = False


_SHARED: dict = {}


def _shared(plan: CohortPlan) -> SharedCircuit:
    """The plan's :class:`SharedCircuit`, built once per process (kept for the last few plans)."""
    key = (plan.fingerprint, plan.cells, plan.counts)
    if key not in _SHARED:
        if len(_SHARED) >= 4:
            _SHARED.pop(next(iter(_SHARED)))
        _SHARED[key] = shared_circuit(plan.template, plan.cells, plan.counts)
    return _SHARED[key]


def compute_chunk(plan: CohortPlan, index: int, subjects: Subjects | None = None) -> _Chunk:
    """The outputs of chunk ``index`` of the subjects ``subjects`` (default the plan's rows of it; a Dask task is
    sent its own rows and a plan without the table, :func:`_chunks`): the rules evaluated for its rows
    (:func:`generate`), every subject's cell values formed at once on the shared circuit (:func:`cell_values`), each
    subject solved at its own harmonics by the compiled loop kernel (:func:`solve_shared`; without numba,
    :func:`lineanalog.solve` on the subject's network with the same cells), and the waveforms and indices of all of
    them formed together."""
    from lineanalog.frequency.loops import loop_kernel
    from lineanalog.time.transient import Periodic

    started, cpu = time.perf_counter(), time.process_time()
    rows = plan.chunk(index)
    n = rows.stop - rows.start
    arrays = {spec.name: spec.empty(n, plan.sizes) for spec in plan.outputs}
    status = np.ones(n, dtype=np.int8)
    messages = [""] * n
    t0 = time.perf_counter()
    if subjects is None:
        subjects = plan.subjects.rows(rows)
    if subjects.n != n:
        raise ValueError(f"chunk {index} has {n} subjects, {subjects.n} were given")
    cohort = generate(subjects, template=plan.template)   # the rules for this chunk's rows only
    t1 = time.perf_counter()
    shared = _shared(plan)
    values = cell_values(shared, cohort, slice(None))
    kernel = loop_kernel("auto", True)
    t2 = time.perf_counter()
    tab = cohort.subjects.table
    nf, ns = plan.harmonics + 1, len(SITES)
    frequencies = np.arange(nf)[None, :] * (tab["hr"] / 60.0)[:, None]
    transfer = {"zin": np.empty((n, nf), dtype=complex), "pressure": np.empty((n, nf, ns), dtype=complex),
                "flow": np.empty((n, nf, ns), dtype=complex)}
    work = None
    for k in range(n):
        try:
            if kernel is not None:
                if work is None:
                    work = (np.empty((nf, shared.circuit.n_nodes), dtype=complex),
                            np.empty((nf, shared.circuit.n_branches), dtype=complex))
                zin, pressure, flow = solve_shared(shared, cohort, values, k, frequencies[k], kernel, work)
            else:
                zin, pressure, flow = _solve_subject_network(shared, cohort.network(k), frequencies[k])
        except LineanalogError as error:
            status[k] = 2
            messages[k] = " ".join(str(error).split())
            continue
        transfer["zin"][k], transfer["pressure"][k], transfer["flow"][k] = zin, pressure, flow
    t3 = time.perf_counter()
    ok = np.flatnonzero(status == 1)
    try:
        harmonics = [Periodic.from_samples(cohort.inflow_t[k], cohort.inflow_q[k], harmonics=plan.harmonics)
                     for k in ok]
        p_out = cohort._parts["p_out_pa"] * tab["p_out"][ok]
        distances = cohort.length[ok] @ shared.path.T
        out = _outputs_of_group(distances, harmonics, {key: v[ok] for key, v in transfer.items()},
                                frequencies[ok], p_out, plan.times, SITES) if ok.size else {}
    except LineanalogError as error:
        status[ok] = 2
        for k in ok:
            messages[k] = " ".join(str(error).split())
        out = {}
    if out:
        out["cf_pwv_prescribed"] = cohort.cf_pwv_prescribed[ok]
    for name, value in out.items():
        arrays[name][ok] = value
    post = time.perf_counter() - t3
    return _Chunk(index, rows.start, rows.stop, arrays, status, messages, time.perf_counter() - started,
                  t1 - t0, t2 - t1, t3 - t2, post, cpu=time.process_time() - cpu,
                  failed=int(np.count_nonzero(status == 2)))


def _solve_subject_network(shared: SharedCircuit, network, frequencies):
    """:func:`solve_shared`'s answer by :func:`lineanalog.solve` on the subject's own network and a circuit of the
    same cells (the path without numba, and the reference the tests compare with)."""
    from lineanalog.circuit.cells import build_circuit
    from lineanalog.time.periodic import flow_driven

    driven = flow_driven(network)
    circuit = build_circuit(driven, shape=shared.shape, counts=[int(c) for c in shared.counts], warn_cutoff=False)
    sites = {label: (network.vessels[seg - 1].name, fraction) for label, (seg, fraction) in SITES.items()}
    transfer = _solve_subjects([network], frequencies, sites, circuits=[circuit])
    return transfer["zin"][0], transfer["pressure"][0], transfer["flow"][0]


def run_chunk(plan: CohortPlan, index: int, store=None, subjects: Subjects | None = None) -> _Chunk:
    """:func:`compute_chunk`, and with ``store`` (the ``.partial`` Zarr store, made by the client with every
    array's metadata) its results written into the chunk's own region there by this process
    (:func:`lineanalog.study.store.write_chunk`): what comes back is then the chunk's timings and failures only, so
    no result passes through the client."""
    result = compute_chunk(plan, index, subjects)
    if store is None:
        return result
    from lineanalog.study.store import write_chunk

    t0, cpu = time.perf_counter(), time.process_time()
    write_chunk(store, result)
    result.write = time.perf_counter() - t0
    result.seconds += result.write
    result.cpu += time.process_time() - cpu
    result.arrays, result.message, result.written = {}, [], True
    return result


# --- running --------------------------------------------------------------------------------------------------------
@dataclass
class CohortRun:
    """What :func:`run_cohort` did: the results, the plan, chunks skipped (resumed) and computed, the time, and
    where it went (s, summed over the chunks computed: the rules, the cells' values, solving, forming the outputs,
    writing them into the store, each where it ran, wall; ``cpu_seconds`` the chunks' CPU time, which a loaded
    machine does not inflate)."""

    dataset: object
    plan: CohortPlan
    skipped: int
    computed: int
    failed: int
    seconds: float
    rules_seconds: float
    generation_seconds: float
    solve_seconds: float
    post_seconds: float
    write_seconds: float
    cpu_seconds: float
    subjects_computed: int
    workers: int
    executor: str
    output: Path | None = None


def _chunks(runner, plan, todo, store=None):
    """The chunks ``todo`` computed (and with ``store`` written, :func:`run_chunk`) serially or one Dask task
    each; results as they complete.  On Dask the plan without the subjects' table (:func:`_worker_plan`) is a task
    of its own that every chunk depends on, fetched once per worker, and each chunk's task carries its own rows of
    the table only (25 numbers a subject): what a worker is sent does not grow with the cohort."""
    client = getattr(runner, "client", None)
    if client is None:
        for index in todo:
            yield run_chunk(plan, index, store)
        return
    import uuid

    from distributed import as_completed

    run = uuid.uuid4().hex[:12]
    plan_future = client.submit(_identity, _worker_plan(plan), key=f"lineanalog-cohort-plan-{run}", pure=False)
    futures = [client.submit(run_chunk, plan_future, index, None if store is None else str(store),
                             plan.subjects.rows(plan.chunk(index)), key=f"lineanalog-cohort-chunk-{run}-{index}",
                             pure=False) for index in todo]
    try:
        for future in as_completed(futures):
            result = future.result()
            future.release()
            yield result
    finally:
        client.cancel(futures + [plan_future])


def _identity(value):
    return value


def _worker_plan(plan: CohortPlan) -> CohortPlan:
    """``plan`` as the workers get it: without the subjects' table and their coordinates (the store's, made by the
    client), ``values`` kept as an (n, 0) array for the chunk arithmetic."""
    return dataclasses.replace(plan, subjects=None, values=np.zeros((plan.n, 0)))


def run_cohort(store=None, *, subjects=None, harmonics: int = 50, samples: int = 100, cells: str = DEFAULT_CELLS,
               population=None, workers: int | None = None, scheduler: str | None = None, client=None,
               chunk_size: int | None = None,
               resume: bool = False, overwrite: bool = False, on_chunk=None, on_start=None) -> CohortRun:
    """Regenerate and solve the cohort (or the subjects numbered ``subjects``) and collect its outputs.

    Parameters
    ----------
    store : path, optional
        ``.zarr`` or ``.nc``, written chunk by chunk through ``<store>.partial`` exactly as ``lineanalog sweep``
        does (:mod:`lineanalog.study.store`); in memory without it.
    subjects : list of int or Subjects, optional
        Subject numbers of the database's table, or a table read by :func:`read_subjects` (default: all of the
        database's).
    harmonics, samples : int
        Harmonics of each inflow (its own heart rate's), and samples per beat of the stored waveforms.
    cells : str
        The discretisation every subject shares (:func:`parse_cells`): default ``"rule-0.3"``, the tolerance rule's
        T cells at the tolerance 0.3 for each segment's most demanding subject; ``"rule"`` at the template's 1e-3;
        ``"exact-N"`` or ``"T-N"``, N cells per segment.  ``docs/cohort/README.md`` gives each one's accuracy
        against a fine solve and its cost.
    population : Subjects, optional
        The table whose most demanding subject sets the rule's counts (default: the table ``subjects`` were taken
        from, so a subject's numbers do not depend on which others are run with it).
    workers, scheduler, client, chunk_size, resume, overwrite, on_chunk, on_start :
        As for :func:`lineanalog.study.run_study` (``on_chunk`` is told a
        :class:`~lineanalog.study.runner.ChunkDone`).

    Returns
    -------
    CohortRun
        ``dataset``: dims ``variant`` (one per subject, in the order given) and ``time`` (the beat as a fraction,
        since the heart rate varies); the subjects' inputs as coordinates (SI); one variable per output
        (:func:`cohort_outputs`).
    """
    from lineanalog.study import store as stores
    from lineanalog.study.runner import ChunkDone, _check_destination, executor

    started = time.perf_counter()
    if not isinstance(subjects, Subjects):
        table = read_subjects()
        subjects = table if subjects is None else table.select(subjects)
        population = table if population is None else population
    plan = _plan(subjects, _template(), harmonics=harmonics, samples=samples, chunk_size=chunk_size, cells=cells,
                 population=population)
    output = partial = None
    if store is not None:
        output = Path(store)
        stores.output_format(output)
        partial = stores.partial_path(output)
        _check_destination(output, partial, resume=resume, overwrite=overwrite)
        if resume and partial.exists():
            stored = stores.open_results(partial)
            plan.chunk_size = int(stored.attrs.get("chunk_size", plan.chunk_size))
            stored.close()
    totals = {"rules": 0.0, "generation": 0.0, "solve": 0.0, "post": 0.0, "write": 0.0, "cpu": 0.0}
    computed = failed = 0
    with executor(workers=workers, scheduler=scheduler, client=client) as runner:
        if store is None:
            sink = stores.MemorySink(plan)
        else:
            if partial.exists() and not resume:
                import shutil

                shutil.rmtree(partial)
            sink = stores.ZarrSink(plan, partial, resume=resume)
        done = sink.done()
        todo = [i for i in range(plan.n_chunks) if i not in done]
        if on_start is not None:
            on_start(plan, sorted(done))
        variants_done = sum(plan.chunk(i).stop - plan.chunk(i).start for i in done)
        for count, result in enumerate(_chunks(runner, plan, todo, None if store is None else partial), start=1):
            if not result.written:
                sink.write(result)
            for key in totals:
                totals[key] += getattr(result, key)
            failed += result.failed
            variants_done += result.stop - result.start
            computed += result.stop - result.start
            if on_chunk is not None:
                on_chunk(ChunkDone(result.index, len(done) + count, plan.n_chunks, variants_done, plan.n, failed))
        worker_count = getattr(runner, "workers", 1)
        kind = "serial" if getattr(runner, "client", None) is None else "dask"
    if store is None:
        ds = sink.result()
    else:
        sink.mark_complete()
        stores.finalise(partial, output, overwrite=overwrite)
        ds = stores.open_results(output)
    failed_total = int(np.count_nonzero(np.asarray(ds["status"]) == 2))
    return CohortRun(dataset=ds, plan=plan, skipped=len(done), computed=len(todo), failed=failed_total,
                     seconds=time.perf_counter() - started, rules_seconds=totals["rules"],
                     generation_seconds=totals["generation"], solve_seconds=totals["solve"],
                     post_seconds=totals["post"], write_seconds=totals["write"], cpu_seconds=totals["cpu"],
                     subjects_computed=computed,
                     workers=worker_count, executor=kind,
                     output=output)
