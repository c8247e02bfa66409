"""Figures of ``lineanalog run``: input impedance over frequency, pressure amplitude along source-terminal paths.

Each function draws into a given figure (``fig``) or a new one, saves it when given a ``path`` (PNG, and the
formats of :func:`lineanalog.plotting.saving`), and returns the figure.  A new figure is placed by
:mod:`lineanalog.plotting.layout` (drawn once, its texts plain: no mathtext), its curves are one line collection
per panel, and its PNG is written at zlib level 1: ``lineanalog run`` writes both by default, and they are the
command's largest cost after the solve (benchmarks/figure_speed.py).
"""

from __future__ import annotations

import numpy as np

from lineanalog.model import units
from lineanalog.plotting import (
    branch_groups,
    collector_paused,
    draw_lines,
    figure_for,
    outside_legend,
    plain,
    save,
    terminal_vessel,
    title,
)
from lineanalog.plotting.layout import PAD, Ruler, decade_ticks, glyph_label, place_column, ticks_in_view

__all__ = ["input_impedance_figure", "pressure_along_paths_figure", "path_profile"]

FAST_PNG = 1
"""zlib level of the figures' PNG files (see :func:`lineanalog.plotting.save`)."""

DPI = 120
"""Pixels per inch of the PNG files; a new figure is made at this resolution, so that the texts measured for its
layout are the ones drawn (matplotlib keeps text metrics per renderer and resolution)."""


@collector_paused()
def input_impedance_figure(solution, path=None, system="CGS", *, fig=None):
    """Modulus and phase of Z_in(f) at the source node; saved to ``path`` when given.  Returns the figure."""
    unit = units.unit_label("resistance", system)
    order = np.argsort(solution.f)
    f, z = solution.f[order], solution.input_impedance()[order]
    finite = np.isfinite(z)
    placed = fig is None
    fig = figure_for(fig, (7, 6), layout=None, dpi=DPI)
    top, bottom = fig.subplots(2, 1, sharex=True)
    top.plot(f[finite], np.abs(z[finite]) * units.from_si(1.0, "resistance", unit), "o-", ms=3)
    top.set_ylabel(glyph_label("|Zᵢₙ|", unit))
    top.set_yscale("log")
    decade_ticks(top.yaxis)
    top.grid(True, which="both", alpha=0.3)
    bottom.plot(f[finite], np.degrees(np.unwrap(np.angle(z[finite]))), "o-", ms=3)
    bottom.axhline(0.0, color="k", lw=0.6)
    bottom.set_ylabel("phase of Zᵢₙ (deg)")
    bottom.set_xlabel("frequency (Hz)")
    bottom.grid(True, alpha=0.3)
    network = solution.network
    text = f"Input impedance at '{network.source.node}'" + (f"\n{network.title}" if network.title else "")
    if placed:  # the title's width: the axes' less a margin's (~1.2 in); at a fixed place (no search for room)
        ruler = Ruler(fig)
        ticks_in_view(top, bottom)
        top.set_title(ruler.wrap(plain(text), fig.get_size_inches()[0] - 1.2, 10), fontsize=10, y=1.0)
        place_column(fig, [top, bottom], ruler=ruler)
    else:
        title(top, text)
    save(fig, path, DPI, compress_level=FAST_PNG)
    return fig


def path_profile(solution, terminal, rows=None):
    """Distance from the source (m) and pressure (nf, n) along the path from the source node to ``terminal``;
    ``rows`` (indices into ``solution.f``): those frequencies only, in that order (nf = len(rows))."""
    distance, values, offset = [], [], 0.0
    for vessel, along in solution.network.path_segments(terminal):
        s, p = solution.pressure_profile(vessel.name, rows)
        if not along:  # the path runs distal -> proximal through this vessel
            s, p = vessel.length - s[::-1], p[:, ::-1]
        distance.append(offset + s)
        values.append(p)
        offset += vessel.length
    return np.concatenate(distance), np.concatenate(values, axis=1)


@collector_paused()
def pressure_along_paths_figure(solution, path=None, system="CGS", max_panels=4, *, fig=None):
    """|P| along the path from the source to each terminal, at up to ``max_panels`` frequencies: one line per
    terminal vessel, coloured by the region its path leaves the trunk by, mirror pairs (equal results) drawn
    once.  Saved to ``path`` when given; returns the figure."""
    f = solution.f
    candidates = np.argsort(f)
    nonzero = [i for i in candidates if f[i] > 0] or list(candidates)
    picks = [nonzero[int(round(k))] for k in np.linspace(0, len(nonzero) - 1, min(max_panels, len(nonzero)))]
    picks = list(dict.fromkeys(picks))
    length_unit, pressure_unit = units.unit_label("length", system), units.unit_label("pressure", system)
    to_length = units.from_si(1.0, "length", length_unit)
    to_pressure = units.from_si(1.0, "pressure", pressure_unit)
    network = solution.network
    terminals = network.terminal_nodes
    many = len(terminals) > 10
    placed = fig is None
    fig = figure_for(fig, (9.5 if many else 7, 2.4 * len(picks) + 0.9), layout=None, dpi=DPI)
    axes = fig.subplots(len(picks), 1, sharex=True, squeeze=False)[:, 0]
    # the plotted frequencies only: every frequency of every path was 245–290 MB at 1000 frequencies (adan56, pwdb)
    profiles = [path_profile(solution, terminal, picks) for terminal in terminals]
    xs = [d * to_length for d, _ in profiles]
    ys = [[np.abs(p[k]) * to_pressure for _, p in profiles] for k in range(len(picks))]
    groups = branch_groups(network, terminals)
    names = [terminal_vessel(network, t) for t in terminals]
    handles, labels, note = draw_lines(axes, xs, ys, names, groups=[groups[t] for t in terminals], collect=True)
    for ax, i in zip(axes, picks):
        ax.set_ylabel(glyph_label("|P|", pressure_unit))
        ax.set_title(f"{f[i]:g} Hz", fontsize=9, y=1.0)  # placed: no search for the x axis above
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel(glyph_label("distance from the source along the path", length_unit))
    legend_title = "terminal vessel" + ("\n(colour: region)" if many else "")
    text = (f"Pressure amplitude from '{network.source.node}' to each terminal (unit source)"
            + (f"\n{network.title}" if network.title else "") + (f"\n{note}" if note else ""))
    if not placed:  # the caller's figure and layout
        if len(handles) > 1:
            outside_legend(fig, handles, labels, title=legend_title)
        title(fig, text, 10)
        save(fig, path, DPI, compress_level=FAST_PNG)
        return fig
    ticks_in_view(*axes)
    width, height = fig.get_size_inches()
    ruler, beside = Ruler(fig), 0.0
    if len(handles) > 1:
        legend = _fixed_legend(fig, handles, labels, title=legend_title)
        beside = legend.get_window_extent(ruler.renderer).width / fig.dpi + 0.15  # and a gap to the title
    across = width - beside - 2 * PAD
    heading = ruler.wrap(plain(text), across, 10)
    fig.suptitle(heading, fontsize=10, x=(PAD + 0.5 * across) / width, y=1.0 - PAD / height, va="top")
    place_column(fig, axes, top=ruler.size(heading, 10)[1] + 0.08, right=beside, ruler=ruler)
    save(fig, path, DPI, compress_level=FAST_PNG)
    return fig


def _fixed_legend(fig, handles, labels, *, title=None, fontsize=6.5):
    """The legend of :func:`lineanalog.plotting.outside_legend` on a figure without a layout engine: at the
    top right corner, in as many columns as the figure's height needs."""
    width, height = fig.get_size_inches()
    rows = max(4, int(0.85 * height * 72.0 / (1.45 * fontsize)) - (2 if title else 0))
    ncol = max(1, -(-len(labels) // rows))
    return fig.legend(handles, labels, loc="upper right", bbox_to_anchor=(1.0 - PAD / width, 1.0 - PAD / height),
                      fontsize=fontsize, ncol=ncol, title=title, title_fontsize=fontsize, frameon=False,
                      borderaxespad=0.0, borderpad=0.0)
