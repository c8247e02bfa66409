"""Figures of ``lineanalog analogue``: the hardware-style analogue against the frequency-exact network and the
continuous reference."""

from __future__ import annotations

import numpy as np

from lineanalog.model import units
from lineanalog.plotting import axes_for, figure_for, label, log_ticks, plain, save, title

__all__ = ["input_impedance_figure", "pressure_figure", "error_figure", "design_sweep_figure"]


def _scale(dimension, system):
    unit = units.unit_label(dimension, system)
    return unit, units.from_si(1.0, dimension, unit)


def _colours(name, count, low, high):
    from matplotlib import colormaps

    return colormaps[name](np.linspace(low, high, count))


def _phase(z):
    return np.degrees(np.unwrap(np.angle(z)))


def input_impedance_figure(study, path=None, system="CGS", *, fig=None):
    """|Z_in| and phase over frequency: reference, frequency-exact and analogue networks at each cell count.
    Saved to ``path`` when given; returns the figure."""
    unit, to = _scale("resistance", system)
    f = study.f
    fig = figure_for(fig, (7.5, 6.5))
    top, bottom = fig.subplots(2, 1, sharex=True)
    ref = study.reference.input_impedance
    top.plot(f, np.abs(ref) * to, "k-", lw=2.2, label="continuous reference (Womersley)")
    bottom.plot(f, _phase(ref), "k-", lw=2.2)
    colours = _colours("viridis", len(study.cells), 0.1, 0.85)
    for colour, n in zip(colours, study.cells):
        z = study.z_analogue[n]
        top.plot(f, np.abs(z) * to, "-", color=colour, lw=1.1, label=f"analogue, {n} cell(s)/segment")
        bottom.plot(f, _phase(z), "-", color=colour, lw=1.1)
    n = study.cells[-1]
    top.plot(f, np.abs(study.z_exact[n]) * to, "--", color="tab:red", lw=1.0,
             label=f"frequency-exact, {n} cells/segment")
    bottom.plot(f, _phase(study.z_exact[n]), "--", color="tab:red", lw=1.0)
    top.axvline(study.design_frequency, color="0.5", lw=0.8, ls=":")
    bottom.axvline(study.design_frequency, color="0.5", lw=0.8, ls=":")
    top.set_ylabel(label(r"$|Z_\mathrm{in}|$", unit))
    top.set_yscale("log")
    top.grid(True, which="both", alpha=0.3)
    top.legend(fontsize=7)
    bottom.set_ylabel(r"phase of $Z_\mathrm{in}$ (deg)")
    bottom.set_xlabel(f"frequency (Hz); dotted: design frequency {study.design_frequency:g} Hz")
    bottom.grid(True, alpha=0.3)
    title(top, f"Input impedance, {study.shape} cells, values fixed at {study.design_frequency:g} Hz"
          + (f"\n{study.network.title}" if study.network.title else ""), 9)
    save(fig, path)
    return fig


def pressure_figure(study, path=None, system="CGS", frequencies=(1.0, 5.0, 10.0, 20.0), *, fig=None):
    """|P| along the study path at a few frequencies: reference and analogue at each cell count.  Saved to
    ``path`` when given; returns the figure."""
    length_unit, to_length = _scale("length", system)
    pressure_unit, to_pressure = _scale("pressure", system)
    picks = list(dict.fromkeys(int(np.argmin(np.abs(study.f - fx))) for fx in frequencies))
    fig = figure_for(fig, (7.5, 2.3 * len(picks) + 0.9))
    axes = fig.subplots(len(picks), 1, sharex=True, squeeze=False)
    s = study.positions * to_length
    colours = _colours("viridis", len(study.cells), 0.1, 0.85)
    for ax, i in zip(axes[:, 0], picks):
        ax.plot(s, np.abs(study.reference.pressure[i]) * to_pressure, "k-", lw=2.2, label="reference")
        for colour, n in zip(colours, study.cells):
            ax.plot(s, np.abs(study.p_analogue[n][i]) * to_pressure, "-", color=colour, lw=1.0,
                    label=f"analogue, {n}/segment")
        ax.set_title(f"{study.f[i]:g} Hz", fontsize=9)
        ax.set_ylabel(label("|P|", pressure_unit))
        ax.grid(True, alpha=0.3)
    axes[0, 0].legend(fontsize=7, ncol=2)
    boundaries = np.cumsum([study.network.vessel(name).length for name in study.path])[:-1] * to_length
    for ax in axes[:, 0]:
        for x in boundaries:
            ax.axvline(x, color="0.8", lw=0.6)
    axes[-1, 0].set_xlabel(label("distance from the source", length_unit) + "; grey lines: vessel ends")
    title(fig, f"Pressure amplitude along {plain(study.path_label)}\n(unit source; analogue values fixed at "
               f"{study.design_frequency:g} Hz, {study.shape} cells)", 10, literal=False)
    save(fig, path)
    return fig


def error_figure(study, path=None, *, ax=None):
    """Relative errors against cells per segment (log-log, with the cell shape's predicted slope).  Saved to
    ``path`` when given; returns the figure."""
    from lineanalog.analysis.analogue import impedance_error, profile_error

    ref = study.reference
    k_d = int(np.argmin(np.abs(study.f - study.design_frequency)))
    n = np.array(study.cells, dtype=float)
    z_in = r"$Z_\mathrm{in}$"
    exact_key = f"frequency-exact, max over 0–20 Hz ({z_in})"
    series = {
        f"analogue, max over 0–20 Hz ({z_in})": [impedance_error(study.z_analogue[c], ref.input_impedance).max()
                                                 for c in study.cells],
        f"analogue, at $f_d$ = {study.design_frequency:g} Hz ({z_in})": [
            impedance_error(study.z_analogue[c], ref.input_impedance)[k_d] for c in study.cells],
        exact_key: [impedance_error(study.z_exact[c], ref.input_impedance).max() for c in study.cells],
        "analogue, max over 0–20 Hz ($P$ along the vessel)": [profile_error(study.p_analogue[c], ref.pressure).max()
                                                              for c in study.cells],
    }
    fig, ax = axes_for(ax, (7, 5))
    for (name, values), style in zip(series.items(), ("o-", "s-", "^--", "d:")):
        ax.loglog(n, values, style, label=name)
    order = 1 if study.shape == "gamma" else 2
    if n.size >= 2:
        anchor = series[exact_key][0]
        ax.loglog(n, anchor * (n / n[0]) ** -order, "k:", lw=0.8, label=f"slope −{order} ({study.shape} cells)")
    ax.set_xlabel("cells per segment")
    ax.set_ylabel("relative error against the continuous reference")
    ax.grid(True, which="both", alpha=0.3)
    ax.legend(fontsize=7)
    ax.set_title("Error against cells per segment", fontsize=10)
    save(fig, path)
    return fig


def design_sweep_figure(study, path=None, *, fig=None):
    """Error of Z_in over frequency for each design frequency, at ``study.sweep_cells`` cells per segment, and
    the largest error against the design frequency.  At 0 Hz the analogue is exact by construction (only its
    resistances act), so the error there is rounding (~1e-15) and would stretch the log axis over ten decades:
    0 Hz is left out and the figure says so.  Saved to ``path`` when given; returns the figure."""
    from lineanalog.analysis.analogue import impedance_error

    ref = study.reference
    fig = figure_for(fig, (10, 4.4))
    left, right = fig.subplots(1, 2)
    colours = _colours("plasma", len(study.design_frequencies), 0.05, 0.85)
    shown = study.f > 0
    worst = []
    for colour, fd in zip(colours, study.design_frequencies):
        error = impedance_error(study.z_sweep[fd], ref.input_impedance)
        worst.append(error[shown].max() if shown.any() else error.max())
        left.semilogy(study.f[shown], np.where(error[shown] > 0, error[shown], np.nan), color=colour, lw=1.1,
                      label=f"$f_d$ = {fd:g} Hz")
        left.axvline(fd, color=colour, lw=0.6, ls=":")
    exact = impedance_error(study.z_exact[study.sweep_cells], ref.input_impedance) \
        if study.sweep_cells in study.z_exact else None
    if exact is not None:
        left.semilogy(study.f[shown], np.where(exact[shown] > 0, exact[shown], np.nan), "k--", lw=1.0,
                      label="frequency-exact (same cells)")
    left.set_xlabel("frequency (Hz)" + ("; 0 Hz left out (exact there)" if not shown.all() else ""))
    left.set_ylabel(r"$|Z_\mathrm{in} - Z_\mathrm{ref}|\,/\,|Z_\mathrm{ref}|$")
    left.grid(True, which="both", alpha=0.3)
    left.legend(fontsize=7)
    left.set_title(f"{study.sweep_cells} {study.shape} cells per segment", fontsize=9)
    right.semilogy(study.design_frequencies, worst, "o-")
    right.set_xlabel("design frequency $f_d$ (Hz)")
    right.set_ylabel(r"largest relative error of $Z_\mathrm{in}$ over the band")
    right.grid(True, which="both", alpha=0.3)
    right.set_title("Error against the design frequency", fontsize=9)
    log_ticks(right)
    save(fig, path)
    return fig
