"""Figures of ``lineanalog compare``: benchmark waveforms over digitised curves, tree impedance and aortic pulse.

Each function takes a result of :mod:`lineanalog.analysis.comparison`, draws into a given figure (``fig``) or a
new one, saves it when given a path (PNG, and the formats of :func:`lineanalog.plotting.saving`) and returns it.
"""

from __future__ import annotations

import numpy as np

from lineanalog.model import units
from lineanalog.plotting import figure_for, plain, save, title

__all__ = ["benchmark_figure", "impedance_figure", "along_figure", "waveforms_figure"]

_P = units.from_si(1.0, "pressure", "mmHg")
_Q = units.from_si(1.0, "flow", "ml/s")
_R = units.from_si(1.0, "resistance", "mmHg*s/ml")
_MODEL, _RAW, _REF = "C0", "0.55", "C3"


def _note(c) -> str:
    return (f"RMS {c.rms / c.amplitude:.1%}, peak {c.peak / c.amplitude:.1%} "
            f"(Δ = 0: {c.rms_raw / c.amplitude:.1%}, {c.peak_raw / c.amplitude:.1%})")


def _reference(ax, curve, scale, label):
    ax.plot(curve.t * 1e3, curve.values * scale, "o", ms=2.6, mfc="none", mew=0.7, color=_REF, label=plain(label))


def _tab10(count):
    from matplotlib import colormaps

    return colormaps["tab10"](np.arange(count) % 10)


def _cmap(name, low, high, count):
    from matplotlib import colormaps

    return colormaps[name](np.linspace(low, high, count))


def benchmark_figure(result, path=None, amplitude_error: float = 0.03, *, fig=None):
    """One row per site (pressure left, flow right), plus a first row: inflow (model and digitised) and the error
    of every curve over the beat.  The model is drawn on the reference's clock (t + Δ, solid) and unshifted
    (dotted grey)."""
    b = result.benchmark
    sites = b.sites
    offset, period, t = result.offset, result.period, result.t
    extras = [c for c in result.comparisons if c.quantity == "pin-pout"]
    rows = len(sites) + 1 + len(extras)
    fig = figure_for(fig, (11.5, 2.35 * rows + 0.3))
    axes = fig.subplots(rows, 2, sharex=True)
    by_site = {(c.site, c.quantity): c for c in result.comparisons}

    def model(ax, values, scale):
        shifted = (t + offset) % period
        order = np.argsort(shifted)
        ax.plot(shifted[order] * 1e3, values[order] * scale, color=_MODEL, lw=1.4, label="model (t + Δ)")
        ax.plot(t * 1e3, values * scale, ":", color=_RAW, lw=1.0, label="model, Δ = 0")

    ax = axes[0, 0]
    q_model = result.pss.waveform.value(t)
    model(ax, q_model, _Q)
    for curve, lag, _ in result.inflow_fits:
        ax.plot(curve.t * 1e3, curve.values * _Q, "o", ms=2.2, mfc="none", mew=0.6,
                label=plain(f"{curve.path.name} ({lag * 1e3:+.0f} ms)"))
    ax.set_ylabel("inflow (ml/s)")
    ax.set_title(f"inflow {plain(result.inflow_path.name)} vs digitised; clock offset Δ = {offset * 1e3:+.1f} ms",
                 fontsize=8)
    ax.legend(fontsize=6.5, loc="upper right")

    ax = axes[0, 1]
    colours = _tab10(len(result.comparisons))
    for c, colour in zip(result.comparisons, colours):
        ax.plot(c.curve.t * 1e3, 100 * c.error / c.amplitude, lw=0.9, color=colour,
                label=f"{plain(c.site)} {'Q' if c.quantity == 'flow' else 'P' if c.quantity == 'pressure' else 'ΔP'} "
                      f"(RMS {c.rms / c.amplitude:.1%})")
    ax.axhline(0.0, color="k", lw=0.6)
    for sign in (-1, 1):
        ax.axhline(sign * 100 * amplitude_error, color="0.6", lw=0.6, ls="--")
    ax.set_ylabel("model − ref (% of $A$)")
    ax.set_title(f"model − digitised at the reference rows, Δ applied (dashed ±{amplitude_error:.0%})", fontsize=8)
    ax.legend(fontsize=6.2, ncol=2, loc="upper right")

    for row, site in enumerate(sites, start=1):
        for col, (quantity, values, scale, unit) in enumerate(
                (("pressure", result.site_pressure[site.label], _P, "mmHg"),
                 ("flow", result.site_flow[site.label], _Q, "ml/s"))):
            ax = axes[row, col]
            model(ax, values, scale)
            comparison = by_site.get((site.label, quantity))
            if comparison is not None:
                _reference(ax, comparison.curve, scale, f"digitised {comparison.curve.path.name}")
                note = _note(comparison)
            else:
                note = "no digitised curve: model only"
            ax.set_ylabel(f"{quantity} ({unit})")
            ax.set_title(plain(f"{site.label} ({site.vessel}, {site.fraction:g} L) — {note}"), fontsize=8)
            ax.legend(fontsize=6.5, loc="upper right")
    for row, comparison in enumerate(extras, start=len(sites) + 1):
        ax = axes[row, 0]
        first, last = sites[0], sites[-1]
        model(ax, result.site_pressure[first.label] - result.site_pressure[last.label], _P)
        _reference(ax, comparison.curve, _P, f"digitised {comparison.curve.path.name}")
        ax.set_ylabel(r"$P_\mathrm{in} - P_\mathrm{out}$ (mmHg)")
        ax.set_title(plain(f"{first.label} − {last.label} pressure — {_note(comparison)}"), fontsize=8)
        ax.legend(fontsize=6.5, loc="upper right")
        axes[row, 1].set_axis_off()
    for ax in axes.ravel():
        ax.grid(True, alpha=0.3)
        ax.set_xlim(0.0, period * 1e3)
    for ax in axes[-1]:
        ax.set_xlabel("time on the reference's clock (ms)")
    if extras:
        axes[-2, 1].tick_params(labelbottom=True)
        axes[-2, 1].set_xlabel("time on the reference's clock (ms)")
    title(fig, f"{b.title} — lineanalog (linear, {result.pss.waveform.harmonics.size - 1} harmonics) against the "
               "digitised reference curves", 10)
    save(fig, path, dpi=110)
    return fig


def impedance_figure(trees, path=None, *, fig=None):
    """|Z_in| and its phase over 0–20 Hz for each tree, with the root's characteristic impedance ρc/A0."""
    fig = figure_for(fig, (7.5, 6.4))
    top, bottom = fig.subplots(2, 1, sharex=True)
    for tree, colour in zip(trees, ("C0", "C1")):
        top.plot(tree.f, np.abs(tree.z_in) * _R, color=colour, lw=1.3, label=plain(tree.tree.name))
        top.axhline(tree.z0_root * _R, color=colour, ls="--", lw=0.9,
                    label=plain(f"{tree.tree.name}: ρc/A0 at the root ({tree.root_vessel})"))
        bottom.plot(tree.f, np.degrees(np.angle(tree.z_in)), color=colour, lw=1.3, label=plain(tree.tree.name))
    top.set_yscale("log")
    top.set_ylabel(r"$|Z_\mathrm{in}|$ (mmHg$\cdot$s/ml)")
    top.set_title("Input impedance at the aortic root (per unit inflow; linear model)", fontsize=10)
    bottom.axhline(0.0, color="k", lw=0.6)
    bottom.set_ylabel(r"phase of $Z_\mathrm{in}$ (deg)")
    bottom.set_xlabel("frequency (Hz)")
    bottom.set_ylim(-90, 90)
    for ax in (top, bottom):
        ax.grid(True, which="both", alpha=0.3)
        ax.legend(fontsize=7.5)
        ax.set_xlim(tree.f[0], tree.f[-1])
    save(fig, path)
    return fig


def _site_lines(ax, tree, labels=True):
    low, high = ax.get_xlim()
    for label, _, d in tree.sites:
        ax.axvline(d * 100, color="0.7", lw=0.7, ls=":")
        if labels:  # named on the side with room: a site at the right edge gets its name on its left
            right = d * 100 > low + 0.97 * (high - low)
            ax.text(d * 100, 1.0, plain(f"{label} " if right else f" {label}"), rotation=90, va="top",
                    ha="right" if right else "left", fontsize=6.5, color="0.35", transform=ax.get_xaxis_transform())


def along_figure(tree, harmonics: int, path=None, *, fig=None):
    """Systolic, mean and diastolic pressure along the aortic path (top) and the amplitude of the first
    ``harmonics`` pressure harmonics along it (bottom)."""
    from lineanalog.time.periodic import pressure_summary

    summary = pressure_summary(tree.t, tree.pressure_along)
    d = tree.distance * 100
    fig = figure_for(fig, (8, 7))
    top, bottom = fig.subplots(2, 1, sharex=True)
    top.plot(d, summary["systolic"] * _P, color="C3", lw=1.4, label="systolic")
    top.plot(d, summary["mean"] * _P, color="k", lw=1.2, label="mean")
    top.plot(d, summary["diastolic"] * _P, color="C0", lw=1.4, label="diastolic")
    top.set_ylabel("pressure (mmHg)")
    top.legend(fontsize=8, loc="center left")
    top.set_title(f"{plain(tree.tree.name)}: pressure along the aorta to the end of {plain(tree.femoral)} "
                  f"({tree.period:.3g} s beat, mean inflow {tree.mean_flow * _Q:.1f} ml/s)", fontsize=9.5)
    colours = _cmap("viridis", 0.0, 0.9, harmonics)
    for k, colour in zip(range(1, harmonics + 1), colours):
        bottom.plot(d, np.abs(tree.harmonics_along[k]) * _P, color=colour, lw=1.3,
                    label=f"k = {k} ({k / tree.period:.2f} Hz)")
    bottom.set_ylabel("$|P_k|$ (mmHg)")
    bottom.set_xlabel("distance from the aortic root along the path (cm)")
    bottom.set_title("amplitude of each pressure harmonic", fontsize=9.5)
    bottom.legend(fontsize=7.5, ncol=2)
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
        ax.set_xlim(0.0, d[-1])
        _site_lines(ax, tree, labels=ax is top)
    save(fig, path)
    return fig


def waveforms_figure(tree, path=None, *, fig=None):
    """The inflow (top) and the pressure over one beat at the sites along the aortic path (bottom)."""
    fig = figure_for(fig, (8, 6.6))
    top, bottom = fig.subplots(2, 1, sharex=True,
                                      gridspec_kw={"height_ratios": [1, 2.2]})
    top.plot(tree.t * 1e3, tree.inflow_q * _Q, color="k", lw=1.2)
    top.set_ylabel("inflow (ml/s)")
    top.set_title(f"{plain(tree.tree.name)}: inflow at the root and the pressure pulse along the aorta", fontsize=9.5)
    colours = _cmap("plasma", 0.0, 0.85, len(tree.sites))
    for j, ((label, vessel, d), colour) in enumerate(zip(tree.sites, colours)):
        bottom.plot(tree.t * 1e3, tree.site_pressure[:, j] * _P, color=colour, lw=1.3,
                    label=plain(f"{label}: {vessel}, {d * 100:.1f} cm"))
    bottom.set_ylabel("pressure (mmHg)")
    bottom.set_xlabel("time (ms)")
    bottom.legend(fontsize=7.5)
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
        ax.set_xlim(0.0, tree.t[-1] * 1e3)
    save(fig, path)
    return fig
