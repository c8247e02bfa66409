"""A visual check of the per-tree figures (issue 25): each command's figures are drawn for two bundled trees — the
55-artery tree (28 terminals, mirror-symmetric legs, a long title) and the bifurcation — by calling the plotting
functions on small solutions, and what can be asserted is asserted on the drawn figure:

- no text outside the canvas: after ``fig.canvas.draw()`` on an Agg canvas, the window extent (tight bounding box)
  of every title, axis (tick labels and label), legend and text lies inside the figure;
- more than one data line on an axes has a key: a legend (the axes' or the figure's), direct labels or a colour bar;
- every axes with data has axis labels, physical ones with their unit in parentheses, typeset (no ASCII ``*`` or
  ``^`` in a label outside mathtext);
- mirror pairs drawn once; the reflection phase unwrapped; a sequential colour map for one-signed data.

One CLI run checks ``--format`` (a PNG, an SVG and a PDF of each figure).
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from lineanalog.examples import load

TREES = ("stergiopulos1992-55", "bifurcation")

# One pixel: window extents are floats rounded to the pixel grid when drawn; a text whose box pokes out by less
# than a pixel is not cut.
PIXEL = 1.0

DIMENSIONLESS = re.compile(r"Γ|\$[^$]*/[^$]*\$|relative|error|index|ratio|cells per|parameter", re.IGNORECASE)


def _drawn(fig):
    from matplotlib.backends.backend_agg import FigureCanvasAgg

    FigureCanvasAgg(fig)
    fig.canvas.draw()
    return fig.canvas.get_renderer()


def _inside(box, canvas) -> bool:
    return (box.x0 >= canvas.x0 - PIXEL and box.y0 >= canvas.y0 - PIXEL and box.x1 <= canvas.x1 + PIXEL
            and box.y1 <= canvas.y1 + PIXEL)


def _data_lines(ax):
    """Lines that carry data (more than two points): not axhline/axvline markers or legend proxies."""
    return [line for line in ax.get_lines() if np.size(line.get_xdata()) > 2 and line.get_visible()]


def _curves(ax) -> list:
    """Every curve drawn with data, as an (n, 2) array: the data lines and each segment (one curve) of the line
    collections (the run figures draw a panel's curves as one collection)."""
    from matplotlib.collections import LineCollection

    lines = [np.column_stack([line.get_xdata(), line.get_ydata()]) for line in _data_lines(ax)]
    return lines + [np.asarray(s) for c in ax.collections if isinstance(c, LineCollection) and c.get_visible()
                    for s in c.get_segments() if len(s) > 2]


def _with_subfigures(fig) -> list:
    return [fig] + [f for sub in fig.subfigs for f in _with_subfigures(sub)]


def _colourbar(ax) -> bool:
    return hasattr(ax, "_colorbar")


def check_figure(fig) -> None:
    renderer = _drawn(fig)
    canvas = fig.bbox
    figures = _with_subfigures(fig)
    legends = [legend for f in figures for legend in f.legends]
    texts = [t for f in figures for t in f.texts] + [t for legend in legends for t in legend.get_texts()]
    texts += [f._suptitle for f in figures if f._suptitle is not None]
    boxes = [(legend.get_window_extent(renderer), "figure legend") for legend in legends]
    for ax in fig.axes:
        for axis, name in ((ax.xaxis, "x axis"), (ax.yaxis, "y axis")):
            box = axis.get_tightbbox(renderer)
            if box is not None:
                boxes.append((box, f"{name} of '{ax.get_title()[:40]}'"))
        texts += [ax.title, ax._left_title, ax._right_title]
        texts += [t for t in ax.texts if not t.get_clip_on()]
        if ax.get_legend() is not None:
            boxes.append((ax.get_legend().get_window_extent(renderer), "legend"))
    for text in texts:
        if text.get_visible() and text.get_text().strip():
            boxes.append((text.get_window_extent(renderer), repr(text.get_text()[:60])))
    outside = [what for box, what in boxes if not _inside(box, canvas)]
    assert not outside, f"text outside the canvas: {outside}"

    for ax in fig.axes:
        if _colourbar(ax):
            assert ax.get_ylabel() or ax.get_xlabel(), "a colour bar without a label"
            continue
        lines = _curves(ax)
        if not lines and not ax.images:
            continue
        if len(lines) > 1:
            keyed = (legends or any(a.get_legend() is not None for a in fig.axes) or ax.texts
                     or any(_colourbar(a) for a in fig.axes))
            assert keyed, f"{len(lines)} lines without a legend or labels on '{ax.get_title()}'"
        for shared, get, name in ((ax.get_shared_x_axes(), "get_xlabel", "x"), (ax.get_shared_y_axes(), "get_ylabel",
                                                                                  "y")):
            siblings = [a for a in shared.get_siblings(ax) if a in fig.axes]  # a shared axis is labelled once
            assert any(getattr(a, get)().strip() for a in siblings), f"no {name} label on '{ax.get_title()}'"
        for label in (ax.get_xlabel(), ax.get_ylabel()):
            if label:
                _check_label(label)


def _check_label(label: str) -> None:
    outside_math = re.sub(r"\$[^$]*\$", "", label)
    assert "*" not in outside_math and "^" not in outside_math, f"unit in ASCII: {label!r}"
    assert re.search(r"\([^)]*\)", label) or DIMENSIONLESS.search(label), f"no unit in {label!r}"


@pytest.fixture(scope="module", params=TREES)
def network(request):
    return load(request.param)


@pytest.fixture(scope="module")
def solution(network):
    from lineanalog.frequency.solver import solve

    return solve(network, np.array([0.0, 1.0, 4.0, 10.0]))


@pytest.fixture(scope="module")
def pulse(network):
    from lineanalog.commands.pulse import _farthest_terminal
    from lineanalog.time.periodic import periodic_steady_state
    from lineanalog.time.transient import Periodic, path_profile, terminal_sites

    t = np.linspace(0.0, 0.9, 91)
    q = 1e-4 * np.clip(np.sin(np.pi * t / 0.3), 0.0, None) * (t < 0.3)
    result = periodic_steady_state(network, Periodic.from_samples(t, q, harmonics=6), samples=64)
    sites = terminal_sites(network)
    p = np.column_stack([result.pressure(v, s) for v, s in sites])
    flow = np.column_stack([result.flow(v, s) for v, s in sites])
    terminal = _farthest_terminal(network)
    return result, p, flow, path_profile(result, terminal), terminal


def _text_boxes(fig, renderer) -> list:
    """(box, what) of every drawn text of a figure placed without a layout engine: titles, legend, axis labels
    and the tick labels within each axis' view."""
    boxes = [(legend.get_window_extent(renderer), "legend") for legend in fig.legends]
    if fig._suptitle is not None:
        boxes.append((fig._suptitle.get_window_extent(renderer), "figure title"))
    for k, ax in enumerate(fig.axes):
        texts = [(ax.title, "title"), (ax.xaxis.label, "x label"), (ax.yaxis.label, "y label")]
        for axis, name in ((ax.xaxis, "x tick"), (ax.yaxis, "y tick")):
            low, high = sorted(axis.get_view_interval())
            texts += [(tick.label1, f"{name} {tick.label1.get_text()}") for tick in axis.get_major_ticks()
                      if low <= tick.get_loc() <= high and tick.label1.get_visible()]
        boxes += [(text.get_window_extent(renderer), f"{what} of axes {k}") for text, what in texts
                  if text.get_visible() and text.get_text().strip()]
    return boxes


def _overlap(a, b) -> bool:
    # PIXEL: boxes are rounded to the pixel grid when drawn; touching within a pixel is not an overlap
    return min(a.x1, b.x1) - max(a.x0, b.x0) > PIXEL and min(a.y1, b.y1) - max(a.y0, b.y0) > PIXEL


def check_placed(fig) -> None:
    """A figure placed by lineanalog.plotting.layout (no layout engine): no two texts overlap, and no text lies
    on an axes (the margins were measured, not found by a layout pass)."""
    assert fig.get_layout_engine() is None
    renderer = _drawn(fig)
    boxes = _text_boxes(fig, renderer)
    for i, (a, what) in enumerate(boxes):
        for b, other in boxes[i + 1:]:
            assert not _overlap(a, b), f"{what} overlaps {other}"
        for k, ax in enumerate(fig.axes):
            assert not _overlap(a, ax.get_window_extent(renderer)), f"{what} lies on axes {k}"


def test_run_figures(solution):
    """The two figures of ``lineanalog run``: their texts inside the canvas and apart, and their content — Z_in's
    modulus (log axis) and phase against frequency, and one curve per path (mirror pairs once) in each panel,
    equal to the path's pressure profile, with a legend entry each."""
    from lineanalog.model import units
    from lineanalog.plotting.layout import power_text
    from lineanalog.plotting.run import input_impedance_figure, path_profile, pressure_along_paths_figure

    network = solution.network
    fig = input_impedance_figure(solution)
    check_figure(fig)
    check_placed(fig)
    top, bottom = fig.axes
    assert top.get_yscale() == "log" and top.get_ylabel() == "|Zᵢₙ| (dyn·s/cm⁵)"
    assert bottom.get_xlabel() == "frequency (Hz)" and "Zᵢₙ" in bottom.get_ylabel()
    z = solution.input_impedance()
    (modulus,), (phase,) = _data_lines(top), _data_lines(bottom)
    np.testing.assert_array_equal(modulus.get_xdata(), solution.f)  # (the solution's f are ascending)
    # the same products as the figure's (the SI value times the unit's factor): equal to the last bit
    np.testing.assert_array_equal(modulus.get_ydata(), np.abs(z) * units.from_si(1.0, "resistance", "dyn*s/cm^5"))
    np.testing.assert_array_equal(phase.get_ydata(), np.degrees(np.unwrap(np.angle(z))))
    # the log axis labelled in Unicode (10³, 2×10³; no mathtext), its ticks all inside the view
    low, high = top.get_ylim()
    ticks = top.yaxis.get_major_ticks()
    assert ticks and all(low <= tick.get_loc() <= high for tick in ticks)
    assert all(tick.label1.get_text() == power_text(tick.get_loc()) for tick in ticks)
    assert any(re.fullmatch("10[⁰¹²³⁴⁵⁶⁷⁸⁹]+", tick.label1.get_text()) for tick in ticks)

    fig = pressure_along_paths_figure(solution)
    check_figure(fig)
    check_placed(fig)
    picks = [i for i in np.argsort(solution.f) if solution.f[i] > 0]  # 3 nonzero frequencies: a panel each
    assert [ax.get_title() for ax in fig.axes] == [f"{solution.f[i]:g} Hz" for i in picks]
    assert fig.axes[-1].get_xlabel() == "distance from the source along the path (cm)"
    assert all(ax.get_ylabel() == "|P| (dyn/cm²)" for ax in fig.axes)
    profiles = [path_profile(solution, t) for t in network.terminal_nodes]
    for terminal, (d_all, p_all) in zip(network.terminal_nodes, profiles):  # the figure gathers its rows alone:
        d_rows, p_rows = path_profile(solution, terminal, picks[::-1])  # the same values, in the order asked
        assert np.array_equal(d_rows, d_all) and np.array_equal(p_rows, p_all[picks[::-1]])
    entries = len(fig.legends[0].get_texts()) if fig.legends else 1  # one curve (the bifurcation's mirror pair)
    for ax, i in zip(fig.axes, picks):
        curves = _curves(ax)
        assert len(curves) == entries <= len(network.terminal_nodes)  # a curve and a legend entry a path
        drawn = [np.column_stack([d * 100.0, np.abs(p[i]) * 10.0]) for d, p in profiles]  # m -> cm, Pa -> dyn/cm²
        for curve in curves:  # each is some path's profile (the same arithmetic: equal to the last bit)
            assert any(c.shape == curve.shape and np.array_equal(c, curve) for c in drawn)
    if len(network.vessels) == 55:  # 28 terminals: the four leg pairs (equal to rounding) drawn once
        lines = len(_curves(fig.axes[0]))
        assert lines < len(network.terminal_nodes)
        assert "right = left" in fig._suptitle.get_text()
        labels = [t.get_text() for t in fig.legends[0].get_texts()]
        assert "L./R. Posterior Tibial" in labels  # vessel names, a mirror pair named once
        assert not any(re.fullmatch(r"[a-z]+\d+", label) for label in labels)  # no node ids (d27)


def test_pulse_figures(network, pulse):
    from lineanalog.commands.step import _path_nodes
    from lineanalog.plotting import branch_groups, terminal_vessel
    from lineanalog.plotting.timedomain import (
        pulse_along_path_figure,
        site_pressure_figure,
        terminal_waveforms_figure,
        wave_diagram_figure,
    )

    result, p, q, (distance, path_p, path_q, z0), terminal = pulse
    names = [network.source.node] + list(network.terminal_nodes)
    labels = [f"{terminal_vessel(network, names[0])} (root)"] + [terminal_vessel(network, n) for n in names[1:]]
    regions = branch_groups(network, network.terminal_nodes)
    title = f"One beat — {network.title}"
    check_figure(terminal_waveforms_figure(result.t, labels, p, q, title=title,
                                           groups=["root"] + [regions[n] for n in names[1:]]))
    along = np.linspace(0.0, distance[-1], 9)
    along_p = np.column_stack([np.interp(along, distance, row) for row in path_p]).T
    check_figure(pulse_along_path_figure(result.t, along, along_p, title=title))
    fig = wave_diagram_figure(distance, result.t, path_p, path_q, z0, nodes=_path_nodes(network, terminal),
                              title=title, pressure_unit="mmHg")
    check_figure(fig)
    pressure = fig.axes[0].images[0]
    assert pressure.get_cmap().name == "viridis" and pressure.norm.vmin > 0  # all-positive: sequential, fitted
    # the step's site figure, here with the pulse's sites (the same function): many lines grouped, a key
    check_figure(site_pressure_figure(result.t, labels, p, pressure_unit="mmHg", title=title,
                                      groups=["root"] + [regions[n] for n in names[1:]]))


def test_step_figures(tmp_path):
    """The step command's own figures (bifurcation; the 55-artery tree has Womersley losses, which the transient
    does not take: its many-site figure is drawn in test_pulse_figures) and ``--format``: PNG, SVG and PDF."""
    from lineanalog.cli import main

    out = tmp_path / "step"
    assert main(["step", "bifurcation", "--cells", "20", "--no-error-estimate", "--format", "svg,pdf",
                 "-o", str(out)]) == 0
    names = sorted(p.name for p in out.iterdir())
    for stem in ("step_pressure", "wave_diagram"):
        assert {f"{stem}.png", f"{stem}.svg", f"{stem}.pdf"} <= set(names)
    assert (out / "wave_diagram.svg").read_text(encoding="utf-8").lstrip().startswith("<?xml")
    assert (out / "wave_diagram.pdf").read_bytes()[:5] == b"%PDF-"


def test_reflection_figure(network):
    from lineanalog.analysis.reflection import reflection_study
    from lineanalog.plotting.reflection import reflection_figure

    study = reflection_study(network, np.linspace(0.5, 20.0, 12))
    fig = reflection_figure(study)
    check_figure(fig)
    for line in _data_lines(fig.axes[1]):  # unwrapped: no jump of more than 180° between neighbours
        y = np.asarray(line.get_ydata(), dtype=float)
        y = y[np.isfinite(y)]
        assert np.all(np.abs(np.diff(y)) < 180.0)


def test_analogue_figures(network):
    from lineanalog.analysis.analogue import analogue_study
    from lineanalog.circuit import analogue
    from lineanalog.plotting import analogue as figures

    # a coarse study (few cells, frequencies and points): the figures, not the numbers, are checked here
    study = analogue_study(analogue.with_womersley(network, 4e-3), cells=(1, 2), design_frequencies=(0.0, 5.0),
                           f=np.linspace(0.0, 20.0, 9), reference_cells=4, points_per_vessel=3)
    check_figure(figures.input_impedance_figure(study))
    check_figure(figures.pressure_figure(study))
    check_figure(figures.error_figure(study))
    fig = figures.design_sweep_figure(study)
    check_figure(fig)
    low = min(line.get_ydata().min() for line in _data_lines(fig.axes[0]))
    assert low > 1e-12  # the 0 Hz points (rounding, ~1e-15) are left out and do not stretch the axis


def test_the_checks_fail_on_the_defects_they_look_for():
    """The checks above can fail: a title cut at the edge, lines without a key, a unit in ASCII, a text on an
    axes, and the same title through :func:`lineanalog.plotting.title`, wrapped, passes."""
    from matplotlib.figure import Figure

    from lineanalog.plotting import title

    long = "Input impedance at 'aortic-root' — " + "a long netlist title " * 8

    def figure(lines=1, ylabel="pressure (mmHg)"):
        fig = Figure(figsize=(6, 4), layout="constrained")
        ax = fig.add_subplot()
        for k in range(lines):
            ax.plot(np.arange(5.0), np.arange(5.0) * k)
        ax.set_xlabel("time (ms)")
        ax.set_ylabel(ylabel)
        return fig, ax

    fig, ax = figure()
    ax.set_title(long)
    with pytest.raises(AssertionError, match="outside the canvas"):
        check_figure(fig)
    fig, ax = figure()
    title(ax, long)
    check_figure(fig)
    with pytest.raises(AssertionError, match="without a legend"):
        check_figure(figure(lines=3)[0])
    with pytest.raises(AssertionError, match="ASCII"):
        check_figure(figure(ylabel="|Z| (dyn*s/cm^5)")[0])
    with pytest.raises(AssertionError, match="no unit"):
        check_figure(figure(ylabel="pressure")[0])
    # a placed figure whose lower panel's title was given no room: it lies on the panel above
    fig = Figure(figsize=(6, 4))
    upper, lower = fig.subplots(2, 1, sharex=True, gridspec_kw={"hspace": 0.0})
    lower.set_title("a title with no room")
    with pytest.raises(AssertionError, match="y tick 0.0 of axes 0 overlaps y tick 1.0 of axes 1"):
        check_placed(fig)  # (the panels touch: the end labels of their y axes meet)
    upper.set_yticks([])
    lower.set_yticks([])
    with pytest.raises(AssertionError, match="title of axes 1 lies on axes 0"):
        check_placed(fig)


def test_an_unknown_format_is_refused_before_any_work(tmp_path, capsys):
    from lineanalog.cli import main

    out = tmp_path / "run"
    assert main(["run", "bifurcation", "--format", "svg,jpg", "-o", str(out)]) == 1
    err = capsys.readouterr().err
    assert "--format: unknown figure format 'jpg'; expected one of: png, svg, pdf" in err
    assert not out.exists()


def test_sobol_figure():
    """``sweep``'s bar chart (indices made up: the layout is checked, not the numbers), with a long title."""
    from lineanalog.plotting.sensitivity import sobol_figure
    from lineanalog.study.sensitivity import SobolIndices

    names = ("vessel.*.stiffness", "vessel.Ascending aorta.area", "termination.*.resistance", "blood.viscosity")

    def indices(output):
        return SobolIndices(output=output, parameters=names, first=np.array([0.5, 0.2, 0.1, 0.01]),
                            first_conf=np.full(4, 0.05), total=np.array([0.6, 0.25, 0.15, 0.02]),
                            total_conf=np.full(4, 0.05), confidence=0.95, base_samples=256)

    check_figure(sobol_figure([indices("pulse_pressure@root"), indices("cf_pwv")],
                              title=load("stergiopulos1992-55").title + ": stiffness, area, resistance, viscosity"))


def test_figures_draw_into_given_axes_and_subfigures(solution, pulse):
    """A notebook composes figures: a function given ``fig`` (here a subfigure) or ``ax`` draws there and returns
    the (sub)figure it drew into."""
    from matplotlib.figure import Figure

    from lineanalog.plotting.run import input_impedance_figure
    from lineanalog.plotting.timedomain import site_pressure_figure

    parent = Figure(figsize=(12, 5), layout="constrained")
    left, right = parent.subfigures(1, 2)
    assert input_impedance_figure(solution, fig=left) is left
    result, p, _, _, _ = pulse
    ax = right.add_subplot()
    assert site_pressure_figure(result.t, ["root"] + [f"t{k}" for k in range(p.shape[1] - 1)], p,
                                pressure_unit="mmHg", ax=ax) is right
    assert len(left.axes) == 2 and ax.get_lines()
    check_figure(parent)
