"""Figures of the time domain: pressure at sites, the x–t wave diagram, the pulse from the root to the periphery.

Each function draws into a given axes (``ax``) or figure (``fig``), or a new figure; saves it when given a
``path`` (PNG, and the formats of :func:`lineanalog.plotting.saving`); and returns the figure.

``python tools/timedomain_figures.py DIR`` regenerates the figures of ``docs/timedomain/`` (see its README).
"""

from __future__ import annotations

import numpy as np

from lineanalog.model import units
from lineanalog.plotting import (
    _inches,
    axes_for,
    colour_scale,
    draw_lines,
    figure_for,
    label,
    outside_legend,
    plain,
    same_curves,
    save,
)
from lineanalog.plotting import title as _wrapped_title

__all__ = ["site_pressure_figure", "wave_diagram_figure", "pulse_along_path_figure", "terminal_waveforms_figure",
           "resample"]

_DPI = 120


def _scale(dimension, unit):
    return units.from_si(1.0, dimension, unit)


def site_pressure_figure(t, labels, pressures, path=None, *, pressure_unit="Pa", title="", fronts=None,
                         groups=None, ax=None):
    """P(t) at sites (one line each; equal curves once; with more than ten, one colour per ``groups`` entry, e.g.
    the vessel); ``fronts`` optional (arrival time, amplitude) per site, marked with dots.  Returns the figure."""
    k = _scale("pressure", pressure_unit)
    many = len(labels) > 10
    own = ax is None
    fig, ax = axes_for(ax, (10 if many else 8, 5.2 if many else 4.8))
    curves = [pressures[:, j] * k for j in range(len(labels))]
    first = same_curves(curves)
    handles, names, note = draw_lines([ax], t * 1e3, [curves], labels, groups=groups, lw=1.0, first=first)
    colour = {i: h.get_color() for i, h in zip([i for i in range(len(labels)) if first[i] == i], handles)}
    if fronts is not None:
        for j, front in enumerate(fronts):
            if front is not None and first[j] == j:
                ax.plot([front[0] * 1e3], [front[1] * k], "o", ms=4, color=colour[j], mec="k", mew=0.5)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel(label("pressure", pressure_unit))
    ax.grid(True, alpha=0.3)
    if len(handles) > 1:
        if many:
            grouped = len(names) < len([i for i in range(len(labels)) if first[i] == i])
            outside_legend(fig, handles, names, title="region (sites)" if grouped else
                           "site" + ("\n(colour: group)" if groups else ""))
        else:
            ax.legend(fontsize=7, ncol=2, loc="best")
    _title(fig if own else ax, title + (" (dots: first fronts)" if title and fronts is not None else ""), note)
    save(fig, path, _DPI)
    return fig


def _title(target, *lines, fontsize=10):
    """The title from the lines given that are not empty (a figure's title, then its notes)."""
    text = "\n".join(line for line in lines if line)
    if text:
        _wrapped_title(target, text, fontsize)


def resample(values, coordinates, count: int, axis: int):
    """``values`` at the centres of ``count`` equal bins of ``coordinates`` (increasing) along ``axis``: bin means
    when there are more than twice as many samples as points (the wave diagram's four picked rows per pixel row
    are averaged, not subsampled), linear interpolation otherwise."""
    values = np.moveaxis(np.asarray(values), axis, 0)
    c = np.asarray(coordinates, dtype=float)
    n = c.size
    grid = c[0] + (np.arange(count) + 0.5) * (c[-1] - c[0]) / count  # the pixels' centres
    if n > 2 * count:
        edges = np.searchsorted(c, np.linspace(c[0], c[-1], count + 1)[:-1], side="left")
        edges = np.minimum(edges, n - 1)
        sums = np.add.reduceat(values, edges, axis=0)
        sizes = np.diff(np.append(edges, n)).astype(float)
        empty = sizes == 0
        if not empty.any():
            return np.moveaxis(sums / sizes.reshape((-1,) + (1,) * (values.ndim - 1)), 0, axis)
    right = np.clip(np.searchsorted(c, grid, side="right"), 1, n - 1)
    left = right - 1
    span = c[right] - c[left]
    w = np.divide(grid - c[left], span, out=np.zeros_like(grid), where=span > 0).clip(0.0, 1.0)
    w = w.reshape((-1,) + (1,) * (values.ndim - 1))
    return np.moveaxis(values[left] * (1.0 - w) + values[right] * w, 0, axis)


def _picked(coordinates, count: int):
    """Indices of at most ``4 count`` samples spread evenly over ``coordinates``: a wave diagram is read at four
    rows per pixel (then averaged by :func:`resample`), so its cost does not grow with the number of steps."""
    c = np.asarray(coordinates)
    if c.size <= 4 * count:
        return np.arange(c.size)
    return np.unique(np.clip(np.searchsorted(c, np.linspace(c[0], c[-1], 4 * count)), 0, c.size - 1))


def _to_pixels(values, x, y, pixels):
    """``values`` (len(y), len(x)) resampled to at most ``pixels`` (columns, rows): drawing time and file size
    follow the figure's resolution, not the number of cells and steps."""
    columns, rows = pixels
    return resample(resample(values, x, min(columns, max(4 * x.size, 2)), 1), y, min(rows, max(y.size, 2)), 0)


def _image(ax, x, y, data, **scale):
    return ax.imshow(data, origin="lower", aspect="auto", interpolation="antialiased",
                     extent=(x[0], x[-1], y[0], y[-1]), **scale)


def wave_diagram_figure(distance, t, p, q, z0, path=None, *, length_unit="cm", pressure_unit="Pa", title="",
                        nodes=(), fig=None):
    """The x–t diagram of a path: pressure (left) and the backward-running wave P− = (P − Z0 Q)/2 (right) as
    colour over distance from the source (horizontal) and time (vertical, upwards), as in the paper's Fig. 1.

    Each panel is an image resampled to the figure's pixels (1–2 s for the bundled trees and for 4534 cells ×
    7377 steps, against minutes for a Gouraud-shaded mesh of every cell and step: ``benchmarks/draw_speed.py``);
    the colour map fits the data (:func:`lineanalog.plotting.colour_scale`): sequential over their range,
    diverging about zero only when they change sign substantially.  ``nodes`` is a list of (distance, name)
    drawn as vertical lines (junctions, vessel joins), named where there is room.  Returns the figure.
    """
    kd, kp = _scale("length", length_unit), _scale("pressure", pressure_unit)
    fig = figure_for(fig, (11, 5.2))
    axes = fig.subplots(1, 2, sharey=True)
    x, y = np.asarray(distance) * kd, np.asarray(t) * 1e3
    width, height = _inches(fig)
    pixels = (int(width * _DPI / 2), int(height * _DPI))
    rows = _picked(y, pixels[1])
    y = y[rows]
    # resampling is linear, so P− = (P − Z0 Q)/2 is formed from the resampled P and Z0 Q (Z0 applied per cell
    # first): the arithmetic runs on pixels, not on cells × steps
    p_pixels = _to_pixels(np.asarray(p)[rows], x, y, pixels)
    zq_pixels = _to_pixels(np.asarray(q)[rows] * np.asarray(z0)[None, :], x, y, pixels)
    pressure = p_pixels * kp
    backward = 0.5 * (p_pixels - zq_pixels) * kp
    image = _image(axes[0], x, y, pressure, **colour_scale(pressure))
    fig.colorbar(image, ax=axes[0], label=label("P", pressure_unit))
    image = _image(axes[1], x, y, backward, **colour_scale(backward))
    fig.colorbar(image, ax=axes[1], label=label(r"$P^- = (P - Z_0 Q)/2$", pressure_unit))
    span = (x[-1] - x[0]) or 1.0
    room = span * 12.0 / (0.4 * width * 72.0)  # a 7-point label and a gap: ~12 pt of a ~0.4·width axes
    for ax, what in zip(axes, ("pressure", "backward-running wave")):
        last = -np.inf
        for d, name in nodes:
            ax.axvline(d * kd, color="w" if ax is axes[0] else "k", lw=0.6, ls="--", alpha=0.7)
            if d * kd - last >= room:
                ax.text(d * kd, 0.99, plain(f" {name}"), rotation=90, va="top", ha="left", fontsize=7,
                        color="w" if ax is axes[0] else "k", transform=ax.get_xaxis_transform(), clip_on=True)
                last = d * kd
        ax.set_xlabel(label("distance from the source along the path", length_unit))
        ax.set_title(what, fontsize=9)
    axes[0].set_ylabel("time (ms)")
    _title(fig, title, "named lines: where the vessel of that name begins" if nodes else "")
    save(fig, path, _DPI)
    return fig


def pulse_along_path_figure(t, distance, p, path=None, *, length_unit="cm", pressure_unit="mmHg", title="",
                            fig=None):
    """Pressure waveforms over one period at positions along a path (colour: distance), and systolic, mean and
    diastolic pressure against distance: how the pulse changes shape from the root to the periphery.  Returns
    the figure."""
    from matplotlib import colormaps
    from matplotlib.cm import ScalarMappable
    from matplotlib.colors import Normalize

    kd, kp = _scale("length", length_unit), _scale("pressure", pressure_unit)
    fig = figure_for(fig, (11, 4.6))
    left, right = fig.subplots(1, 2, gridspec_kw={"width_ratios": [3, 2]})
    d = np.asarray(distance) * kd
    norm = Normalize(d.min(), d.max() if d.max() > d.min() else d.min() + 1.0)
    cmap = colormaps["plasma"]
    for j in range(d.size):
        left.plot(t * 1e3, p[:, j] * kp, color=cmap(0.9 * norm(d[j])), lw=1.1,
                  label=f"{d[j]:.3g} {plain(length_unit)}")
    left.set_xlabel("time in the beat (ms)")
    left.set_ylabel(label("pressure", pressure_unit))
    left.grid(True, alpha=0.3)
    if d.size <= 12:
        left.legend(fontsize=7, ncol=2, title="distance from the root", title_fontsize=7)
    else:
        fig.colorbar(ScalarMappable(norm, cmap), ax=left, label=label("distance from the root", length_unit))
    mean = np.trapezoid(p, t, axis=0) / (t[-1] - t[0])
    right.plot(d, p.max(axis=0) * kp, "o-", ms=3, label="systolic")
    right.plot(d, mean * kp, "s-", ms=3, label="mean")
    right.plot(d, p.min(axis=0) * kp, "v-", ms=3, label="diastolic")
    right.set_xlabel(label("distance from the root", length_unit))
    right.set_ylabel(label("pressure", pressure_unit))
    right.grid(True, alpha=0.3)
    right.legend(fontsize=8)
    _title(fig, title)
    save(fig, path, _DPI)
    return fig


def terminal_waveforms_figure(t, labels, p, q, path=None, *, pressure_unit="mmHg", flow_unit="ml/s", title="",
                              groups=None, fig=None):
    """Pressure (top) and flow (bottom) over one period at the root and every terminal: equal curves (mirror
    branches) drawn once, with more than ten one colour per ``groups`` entry (the region).  Returns the
    figure."""
    kp, kq = _scale("pressure", pressure_unit), _scale("flow", flow_unit)
    many = len(labels) > 10
    fig = figure_for(fig, (10.5 if many else 8, 6.6))
    top, bottom = fig.subplots(2, 1, sharex=True)
    flows = [q[:, j] * kq for j in range(len(labels))]
    # the root carries the sum of the terminals' flows: drawn on its own scale (right) when it would flatten them
    apart = len(labels) > 2 and np.ptp(flows[0]) > 5 * max(np.ptp(f) for f in flows[1:])
    handles, names, note = draw_lines([top, bottom], t * 1e3, [[p[:, j] * kp for j in range(len(labels))], flows],
                                      labels, groups=groups)
    if apart:
        root = bottom.get_lines()[0]
        root.remove()
        bottom.relim()
        bottom.autoscale_view()
        right = bottom.twinx()
        right.plot(t * 1e3, flows[0], color=root.get_color(), lw=root.get_linewidth(), ls=root.get_linestyle())
        right.set_ylabel(label(f"{plain(labels[0])} flow", flow_unit), color=root.get_color(), fontsize=8)
        right.tick_params(axis="y", colors=root.get_color(), labelsize=8)
    top.set_ylabel(label("pressure", pressure_unit))
    bottom.set_ylabel(label("flow", flow_unit))
    bottom.set_xlabel("time in the beat (ms)")
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
    if len(handles) > 1:
        if many:
            outside_legend(fig, handles, names, title="site" + ("\n(colour: region)" if groups else ""))
        else:
            top.legend(handles, names, fontsize=7, ncol=2)
    _title(fig, title, note)
    save(fig, path, _DPI)
    return fig
