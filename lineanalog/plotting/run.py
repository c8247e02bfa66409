"""Figures of ``lineanalog run``: input impedance over frequency, pressure amplitude along source-terminal paths.

Each function draws into a given figure (``fig``) or a new one, saves it when given a ``path`` (PNG, and the
formats of :func:`lineanalog.plotting.saving`), and returns the figure.
"""

from __future__ import annotations

import numpy as np

from lineanalog.model import units
from lineanalog.plotting import (
    branch_groups,
    draw_lines,
    figure_for,
    label,
    outside_legend,
    save,
    terminal_vessel,
    title,
)

__all__ = ["input_impedance_figure", "pressure_along_paths_figure", "path_profile"]


def input_impedance_figure(solution, path=None, system="CGS", *, fig=None):
    """Modulus and phase of Z_in(f) at the source node; saved to ``path`` when given.  Returns the figure."""
    unit = units.unit_label("resistance", system)
    order = np.argsort(solution.f)
    f, z = solution.f[order], solution.input_impedance()[order]
    finite = np.isfinite(z)
    fig = figure_for(fig, (7, 6))
    top, bottom = fig.subplots(2, 1, sharex=True)
    top.plot(f[finite], np.abs(z[finite]) * units.from_si(1.0, "resistance", unit), "o-", ms=3)
    top.set_ylabel(label(r"$|Z_\mathrm{in}|$", unit))
    top.set_yscale("log")
    top.grid(True, which="both", alpha=0.3)
    bottom.plot(f[finite], np.degrees(np.unwrap(np.angle(z[finite]))), "o-", ms=3)
    bottom.axhline(0.0, color="k", lw=0.6)
    bottom.set_ylabel(r"phase of $Z_\mathrm{in}$ (deg)")
    bottom.set_xlabel("frequency (Hz)")
    bottom.grid(True, alpha=0.3)
    network = solution.network
    title(top, f"Input impedance at '{network.source.node}'" + (f"\n{network.title}" if network.title else ""))
    save(fig, path)
    return fig


def path_profile(solution, terminal):
    """Distance from the source (m) and pressure (nf, n) along the path from the source node to ``terminal``."""
    distance, values, offset = [], [], 0.0
    for vessel, along in solution.network.path_segments(terminal):
        s, p = solution.pressure_profile(vessel.name)
        if not along:  # the path runs distal -> proximal through this vessel
            s, p = vessel.length - s[::-1], p[:, ::-1]
        distance.append(offset + s)
        values.append(p)
        offset += vessel.length
    return np.concatenate(distance), np.concatenate(values, axis=1)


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
    fig = figure_for(fig, (9.5 if many else 7, 2.4 * len(picks) + 0.9))
    axes = fig.subplots(len(picks), 1, sharex=True, squeeze=False)[:, 0]
    profiles = [path_profile(solution, terminal) for terminal in terminals]
    xs = [d * to_length for d, _ in profiles]
    ys = [[np.abs(p[i]) * to_pressure for _, p in profiles] for i in picks]
    groups = branch_groups(network, terminals)
    names = [terminal_vessel(network, t) for t in terminals]
    handles, labels, note = draw_lines(axes, xs, ys, names, groups=[groups[t] for t in terminals])
    for ax, i in zip(axes, picks):
        ax.set_ylabel(label("|P|", pressure_unit))
        ax.set_title(f"{f[i]:g} Hz", fontsize=9)
        ax.grid(True, alpha=0.3)
    axes[-1].set_xlabel(label("distance from the source along the path", length_unit))
    if len(handles) > 1:
        outside_legend(fig, handles, labels, title="terminal vessel" + ("\n(colour: region)" if many else ""))
    title(fig, f"Pressure amplitude from '{network.source.node}' to each terminal (unit source)"
          + (f"\n{network.title}" if network.title else "") + (f"\n{note}" if note else ""), 10)
    save(fig, path)
    return fig
