"""The plotting layer's helpers: units typeset, formats parsed, titles wrapped, equal curves found, colour scales
fitted to the data, and the wave diagram's resampling to the figure's pixels."""

from __future__ import annotations

import numpy as np
import pytest

from lineanalog.errors import LineanalogError
from lineanalog.plotting import (
    colour_scale,
    merged_label,
    mirror_note,
    outputs,
    parse_formats,
    same_curves,
    saving,
    unit_text,
    wrap,
)
from lineanalog.plotting.timedomain import resample


def test_units_are_typeset():
    assert unit_text("dyn*s/cm^5") == r"dyn$\cdot$s/cm$^{5}$"
    assert unit_text("mmHg") == "mmHg" and unit_text("ml/s") == "ml/s"
    assert unit_text("cm^5/(dyn*s)") == r"cm$^{5}$/(dyn$\cdot$s)"


def test_formats():
    assert parse_formats(None) == ("png",)
    assert parse_formats(["svg,pdf", "svg"]) == ("png", "svg", "pdf")
    with pytest.raises(LineanalogError, match="unknown figure format 'jpg'.*png, svg, pdf"):
        parse_formats(["jpg"])
    with saving(["pdf"]):
        assert [p.name for p in outputs("a/b.png")] == ["b.png", "b.pdf"]
    assert [p.name for p in outputs("a/b.png")] == ["b.png"]  # the block ended: PNG only again


def test_wrap_keeps_lines_within_the_width():
    text = "55-artery systemic tree (Stergiopulos, Young & Rogge 1992, after Westerhof et al. 1969) " * 3
    lines = wrap(text, 5.0, 10.0).split("\n")
    # 5 in at 10 pt: 360 pt over 6 pt a glyph (0.6 em) = 60 columns
    assert len(lines) > 1 and max(len(line) for line in lines) <= 60


def test_measured_wrap_fits_and_balances():
    """The fixed layout's wrap (lineanalog.plotting.layout.Ruler.wrap): every line, measured whole, within the
    width; as few lines as a greedy fill of whole measured lines; and balanced (no one-word last line here)."""
    from matplotlib.figure import Figure

    from lineanalog.plotting.layout import Ruler

    ruler = Ruler(Figure(dpi=120))
    text = "55-artery systemic tree (Stergiopulos, Young & Rogge 1992, after Westerhof et al. 1969)"
    for width in (2.0, 3.0, 4.5, 5.8, 8.0):
        lines = ruler.wrap(text, width, 10).split("\n")
        assert " ".join(lines) == text
        # summed word widths ignore kerning across a space: well under a point at 10 pt (1/72 in)
        assert all(ruler.size(line, 10)[0] <= width + 1.0 / 72.0 for line in lines), (width, lines)
        greedy, line = [], ""
        for word in text.split(" "):
            longer = f"{line} {word}".strip()
            if line and ruler.size(longer, 10)[0] > width:
                greedy.append(line)
                line = word
            else:
                line = longer
        assert len(lines) == len(greedy) + 1
        assert len(lines) == 1 or " " in lines[-1]
    assert ruler.wrap("one\ntwo words", 8.0, 10) == "one\ntwo words"  # line breaks kept


def test_equal_curves_and_their_names():
    x = np.linspace(0.0, 1.0, 50)
    left, right, other = np.sin(x), np.sin(x) * (1 + 1e-13), np.sin(x) * (1 + 1e-6)
    # 1e-13 relative is rounding (equal); 1e-6 is a physical difference (kept apart)
    assert same_curves([left, right, other]) == [0, 0, 2]
    assert merged_label(["L. Femoral", "R. Femoral"]) == "L./R. Femoral"
    assert merged_label(["R. Internal Carotid", "R. External Carotid"]) == "R. Internal Carotid = R. External Carotid"
    assert mirror_note(["L. Femoral", "R. Femoral", "a"], [0, 0, 2]).startswith("right = left, drawn once")
    assert mirror_note(["a", "b"], [0, 1]) == ""


def test_colour_scales_fit_the_data():
    assert colour_scale(np.array([2.0, 5.0])) == {"cmap": "viridis", "vmin": 2.0, "vmax": 5.0}
    assert colour_scale(np.array([-3.0, 1.0])) == {"cmap": "RdBu_r", "vmin": -3.0, "vmax": 3.0}
    # a front's ringing just below zero (1 % of the range): sequential over the data, not half a diverging map
    assert colour_scale(np.array([-0.01, 1.0]))["cmap"] == "viridis"
    assert colour_scale(np.array([-5.0, -1.0]))["cmap"] == "viridis_r"
    assert colour_scale(np.array([np.nan, 0.5, 1.0, np.inf]))["vmax"] == 1.0


def test_resample_to_pixels():
    c = np.arange(1000.0)
    values = np.column_stack([2.0 * c + 1.0, np.full(c.size, 3.0)])
    centres = c[0] + (np.arange(600) + 0.5) * (c[-1] - c[0]) / 600
    # fewer samples than twice the pixels: linear interpolation, exact for linear data up to rounding
    # (a few operations on numbers below 2000: 1e-12 absolute is far above 2000·eps·few)
    up = resample(values, c, 600, 0)
    assert np.allclose(up[:, 0], 2.0 * centres + 1.0, rtol=0, atol=1e-12) and np.all(up[:, 1] == 3.0)
    # many more: bin means; for linear data the mean of a bin's samples lies within one sample spacing (slope 2)
    # of the value at the bin's centre, and a constant stays constant to rounding
    centres = c[0] + (np.arange(100) + 0.5) * (c[-1] - c[0]) / 100
    down = resample(values, c, 100, 0)
    assert down.shape == (100, 2)
    assert np.max(np.abs(down[:, 0] - (2.0 * centres + 1.0))) <= 2.0
    # a mean of equal values: a sum of k threes is exact (below 2^53) and /k rounds once (0.5 ε); 1e-14 = 45 ε also
    # admits a weighted mean over the 10 samples a bin holds (~20 roundings, 2.2e-15): 4.5x
    assert np.allclose(down[:, 1], 3.0, rtol=1e-14, atol=0)
