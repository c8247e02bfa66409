"""Inflow files: units from the header, the accepted layouts, and a clear error for every kind of bad content."""

from __future__ import annotations

import numpy as np
import pytest

from lineanalog.errors import InputFileError
from lineanalog.io.waveforms import bundled_inflow, bundled_inflow_path, parse_inflow, parse_waveform, read_inflow


def test_units_come_from_the_header():
    t, q = parse_inflow("# a comment\n\ntime (ms); flow (l/min)\n0;6\n500;12\n", "x.csv")
    # one conversion factor each (ms, and l/min = 1e-3/60 m^3/s: two roundings), an ulp per product: 2ε and 3ε
    # (observed exact; 1e-15 and 1e-14 had been allowed)
    np.testing.assert_allclose(t, [0.0, 0.5], rtol=2 * np.finfo(float).eps)
    np.testing.assert_allclose(q, [1e-4, 2e-4], rtol=3 * np.finfo(float).eps)  # 6 l/min = 1e-4 m^3/s


@pytest.mark.parametrize("text", ["0 1e-6\n0.5 2e-6\n", "0\t1e-6\n0.5\t2e-6\n", "0,1e-6\n0.5,2e-6\n"],
                         ids=["spaces", "tabs", "commas"])
def test_without_a_header_the_columns_are_si(text):
    t, q = parse_inflow(text)
    np.testing.assert_array_equal(t, [0.0, 0.5])
    np.testing.assert_array_equal(q, [1e-6, 2e-6])


def test_a_pressure_waveform():
    t, p = parse_waveform("t [s],P [mmHg]\n0,100\n1,120\n", "pressure")
    # 100 × 133.322387415 Pa (the conventional mmHg, exact in decimal): the product's rounding and the literal's,
    # 2ε (observed ε; 1e-12 had been allowed)
    assert p[0] == pytest.approx(13332.2387415, rel=2 * np.finfo(float).eps)


@pytest.mark.parametrize("text, pieces", [
    ("t [s],Q [ml/s]\n0,1\n0.2,2\n0.1,3\n", ["line 4", "time 0.1 is not after", "line 3", "increase strictly"]),
    ("t [s],Q [ml/s]\n0,1\n0,3\n", ["line 3", "time 0 is not after"]),
    ("t [s],Q [ml/s]\n0.0,1.3\n", ["line 2", "only one data line", "at least two"]),
    ("t [s],Q [ml/s]\n0,nan\n1,2\n", ["line 2", "flow is 'nan'", "finite"]),
    ("t [s],Q [ml/s]\n0,1\ninf,2\n", ["line 3", "time is 'inf'"]),
    ("t [s],Q [ml/s]\n0,1\n1,abc\n", ["line 3", "flow 'abc' is not a number"]),
    ("t;Q;Qmls\n0;0;0\n", ["line 1", "header has 3 columns", "expected two"]),
    ("0,1,2\n1,2,3\n", ["line 1", "expected two columns", "found 3"]),
    ("t [s]\n0\n", ["line 1", "header has 1 columns"]),
    ("t [s],P [mmHg]\n0,1\n1,2\n", ["line 1", "header column 2 is 'P'", "flow"]),
    ("t [s],Q\n0,1\n1,2\n", ["line 1", "does not say its unit"]),
    ("t [s],Q [ml/h]\n0,1\n1,1\n", ["line 1", "unknown unit 'ml/h'"]),
    ("t [mmHg],Q [ml/s]\n0,1\n1,1\n", ["line 1", "header column 1"]),
    ("# only a comment\n", ["no data lines"]),
])
def test_bad_content_is_named_by_file_and_line(text, pieces):
    with pytest.raises(InputFileError) as caught:
        parse_inflow(text, "inflow.csv")
    message = str(caught.value)
    assert message.startswith("inflow.csv")
    for piece in pieces:
        assert piece in message, (piece, message)


def test_missing_and_unreadable_files(tmp_path):
    with pytest.raises(InputFileError, match="file not found"):
        read_inflow(tmp_path / "nothing.csv")
    with pytest.raises(InputFileError, match="is a folder"):
        read_inflow(tmp_path)
    (tmp_path / "latin.csv").write_bytes(b"t [s],Q [ml/s]\n0,\xff\n")
    with pytest.raises(InputFileError, match="cannot read"):
        read_inflow(tmp_path / "latin.csv")


def test_the_bundled_inflow():
    """The transcription of Boileau et al. 2015's upper-thoracic-aorta inflow: its documented period and mean
    (0.955 s, 103.1 ml/s), a closed beat, and its header citing the source."""
    t, q = bundled_inflow()
    # the file's "0.955" read once: the nearest double, to an ulp (1e-12 had been set)
    assert t.size == 100 and t[0] == 0.0 and t[-1] == pytest.approx(0.955, rel=np.finfo(float).eps, abs=0)
    assert q[0] == q[-1]
    mean = np.trapezoid(q, t) / t[-1]
    assert mean * 1e6 == pytest.approx(103.085, abs=1e-3)  # 6-digit rounding of the values: ≤ 1e-6 relative
    assert q.max() * 1e6 == pytest.approx(509.158, abs=1e-3) and q.min() < 0  # the peak and the backflow
    header = bundled_inflow_path().read_text(encoding="utf-8")
    for piece in ("Boileau", "doi:10.1002/cnm.2732", "openBF", "uta_inlet.dat", "Apache-2.0"):
        assert piece in header
