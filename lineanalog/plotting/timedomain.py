"""Figures of the time domain: pressure at sites, the x–t wave diagram, the pulse from the root to the periphery.

``python tools/timedomain_figures.py DIR`` regenerates the figures of ``docs/timedomain/`` (see its README).
"""

from __future__ import annotations

import numpy as np

from lineanalog.model import units
from lineanalog.plotting import plain, pyplot

__all__ = ["site_pressure_figure", "wave_diagram_figure", "pulse_along_path_figure", "terminal_waveforms_figure"]


def _scale(dimension, unit):
    return units.from_si(1.0, dimension, unit)


def site_pressure_figure(t, labels, pressures, path, *, pressure_unit="Pa", title="", fronts=None):
    """P(t) at sites (one line each); ``fronts`` optional (arrival times, amplitudes) marked with dots."""
    plt = pyplot()
    k = _scale("pressure", pressure_unit)
    fig, ax = plt.subplots(figsize=(8, 4.8), constrained_layout=True)
    colours = plt.cm.viridis(np.linspace(0, 0.95, len(labels)))
    for j, (label, colour) in enumerate(zip(labels, colours)):
        ax.plot(t * 1e3, pressures[:, j] * k, lw=1.0, color=colour, label=plain(label))
        if fronts is not None and fronts[j] is not None:
            arrival, amplitude = fronts[j]
            ax.plot([arrival * 1e3], [amplitude * k], "o", ms=4, color=colour, mec="k", mew=0.5)
    ax.set_xlabel("time (ms)")
    ax.set_ylabel(f"pressure ({pressure_unit})")
    ax.grid(True, alpha=0.3)
    if len(labels) <= 14:
        ax.legend(fontsize=7, ncol=2, loc="best")
    ax.set_title(plain(title[:100]), fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def wave_diagram_figure(distance, t, p, q, z0, path, *, length_unit="cm", pressure_unit="Pa", title="",
                        nodes=()):
    """The x–t diagram of a path: pressure (left) and the backward-running wave P− = (P − Z0 Q)/2 (right) as
    colour over distance from the source (horizontal) and time (vertical, upwards), as in the paper's Fig. 1.

    ``nodes`` is a list of (distance, name) drawn as vertical lines (junctions, vessel joins).
    """
    plt = pyplot()
    kd, kp = _scale("length", length_unit), _scale("pressure", pressure_unit)
    backward = 0.5 * (p - z0[None, :] * q)
    fig, axes = plt.subplots(1, 2, figsize=(11, 5.2), sharey=True, constrained_layout=True)
    x, y = distance * kd, t * 1e3
    top = np.max(np.abs(p)) * kp or 1.0
    image = axes[0].pcolormesh(x, y, p * kp, shading="gouraud", cmap="viridis")
    fig.colorbar(image, ax=axes[0], label=f"P ({pressure_unit})")
    limit = np.max(np.abs(backward)) * kp or top
    image = axes[1].pcolormesh(x, y, backward * kp, shading="gouraud", cmap="RdBu_r", vmin=-limit, vmax=limit)
    fig.colorbar(image, ax=axes[1], label=f"P− = (P − Z0 Q)/2 ({pressure_unit})")
    for ax, what in zip(axes, ("pressure", "backward-running wave")):
        for d, name in nodes:
            ax.axvline(d * kd, color="w" if ax is axes[0] else "k", lw=0.6, ls="--", alpha=0.7)
            ax.text(d * kd, y[-1], plain(f" {name}"), rotation=90, va="top", ha="left", fontsize=7,
                    color="w" if ax is axes[0] else "k")
        ax.set_xlabel(f"distance from the source along the path ({length_unit})")
        ax.set_title(what, fontsize=9)
    axes[0].set_ylabel("time (ms)")
    fig.suptitle(plain(title[:120]), fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def pulse_along_path_figure(t, distance, p, path, *, length_unit="cm", pressure_unit="mmHg", title=""):
    """Pressure waveforms over one period at positions along a path (colour: distance), and systolic, mean and
    diastolic pressure against distance: how the pulse changes shape from the root to the periphery."""
    plt = pyplot()
    kd, kp = _scale("length", length_unit), _scale("pressure", pressure_unit)
    fig, (left, right) = plt.subplots(1, 2, figsize=(11, 4.6), constrained_layout=True,
                                      gridspec_kw={"width_ratios": [3, 2]})
    colours = plt.cm.plasma(np.linspace(0, 0.9, distance.size))
    for j in range(distance.size):
        left.plot(t * 1e3, p[:, j] * kp, color=colours[j], lw=1.1, label=f"{distance[j] * kd:.3g} {length_unit}")
    left.set_xlabel("time in the beat (ms)")
    left.set_ylabel(f"pressure ({pressure_unit})")
    left.grid(True, alpha=0.3)
    left.legend(fontsize=7, ncol=2, title="distance from the root", title_fontsize=7)
    mean = np.trapezoid(p, t, axis=0) / (t[-1] - t[0])
    right.plot(distance * kd, p.max(axis=0) * kp, "o-", ms=3, label="systolic")
    right.plot(distance * kd, mean * kp, "s-", ms=3, label="mean")
    right.plot(distance * kd, p.min(axis=0) * kp, "v-", ms=3, label="diastolic")
    right.set_xlabel(f"distance from the root ({length_unit})")
    right.set_ylabel(f"pressure ({pressure_unit})")
    right.grid(True, alpha=0.3)
    right.legend(fontsize=8)
    fig.suptitle(plain(title[:120]), fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)


def terminal_waveforms_figure(t, labels, p, q, path, *, pressure_unit="mmHg", flow_unit="ml/s", title=""):
    """Pressure (top) and flow (bottom) over one period at the root and every terminal."""
    plt = pyplot()
    kp, kq = _scale("pressure", pressure_unit), _scale("flow", flow_unit)
    fig, (top, bottom) = plt.subplots(2, 1, figsize=(8, 6.4), sharex=True, constrained_layout=True)
    for j, label in enumerate(labels):
        top.plot(t * 1e3, p[:, j] * kp, lw=1.1, label=plain(label))
        bottom.plot(t * 1e3, q[:, j] * kq, lw=1.1, label=plain(label))
    top.set_ylabel(f"pressure ({pressure_unit})")
    bottom.set_ylabel(f"flow ({flow_unit})")
    bottom.set_xlabel("time in the beat (ms)")
    for ax in (top, bottom):
        ax.grid(True, alpha=0.3)
    if len(labels) <= 14:
        top.legend(fontsize=7, ncol=2)
    fig.suptitle(plain(title[:120]), fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)
