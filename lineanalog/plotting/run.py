"""Figures of ``lineanalog run``: input impedance over frequency, pressure amplitude along source-terminal paths."""

from __future__ import annotations

import numpy as np

from lineanalog.model import units
from lineanalog.plotting import plain, pyplot

__all__ = ["input_impedance_figure", "pressure_along_paths_figure", "path_profile"]


def input_impedance_figure(solution, path, system="CGS"):
    """Modulus and phase of Z_in(f) at the source node, written to ``path`` (PNG)."""
    plt = pyplot()
    unit = units.unit_label("resistance", system)
    order = np.argsort(solution.f)
    f, z = solution.f[order], solution.input_impedance()[order]
    finite = np.isfinite(z)
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(7, 6), constrained_layout=True)
    top.plot(f[finite], np.abs(z[finite]) * units.from_si(1.0, "resistance", unit), "o-", ms=3)
    top.set_ylabel(f"|Z_in| ({unit})")
    top.set_yscale("log")
    top.grid(True, which="both", alpha=0.3)
    bottom.plot(f[finite], np.degrees(np.angle(z[finite])), "o-", ms=3)
    bottom.axhline(0.0, color="k", lw=0.6)
    bottom.set_ylabel("phase of Z_in (deg)")
    bottom.set_xlabel("frequency (Hz)")
    bottom.grid(True, alpha=0.3)
    top.set_title(plain(f"Input impedance at '{solution.network.source.node}' — {solution.network.title}"[:90]),
                  fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)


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


def pressure_along_paths_figure(solution, path, system="CGS", max_panels=4):
    """|P| along the path from the source to each terminal, at up to ``max_panels`` frequencies."""
    plt = pyplot()
    f = solution.f
    candidates = np.argsort(f)
    nonzero = [i for i in candidates if f[i] > 0] or list(candidates)
    picks = [nonzero[int(round(k))] for k in np.linspace(0, len(nonzero) - 1, min(max_panels, len(nonzero)))]
    picks = list(dict.fromkeys(picks))
    length_unit, pressure_unit = units.unit_label("length", system), units.unit_label("pressure", system)
    to_length = units.from_si(1.0, "length", length_unit)
    to_pressure = units.from_si(1.0, "pressure", pressure_unit)
    fig, axes = plt.subplots(len(picks), 1, figsize=(7, 2.4 * len(picks) + 0.6), sharex=True,
                             constrained_layout=True, squeeze=False)
    terminals = solution.network.terminal_nodes
    for ax, i in zip(axes[:, 0], picks):
        for terminal in terminals:
            d, p = path_profile(solution, terminal)
            ax.plot(d * to_length, np.abs(p[i]) * to_pressure, lw=1,
                    label=plain(terminal) if len(terminals) <= 12 else None)
        ax.set_ylabel(f"|P| ({pressure_unit})")
        ax.set_title(f"{f[i]:g} Hz", fontsize=9)
        ax.grid(True, alpha=0.3)
    axes[-1, 0].set_xlabel(f"distance from the source along the path ({length_unit})")
    if len(terminals) <= 12:
        axes[0, 0].legend(fontsize=7, ncol=2)
    fig.suptitle(plain(f"Pressure amplitude from '{solution.network.source.node}' to each terminal"), fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)
