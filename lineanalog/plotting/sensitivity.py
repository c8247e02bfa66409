"""The figure of ``lineanalog sweep --sobol``: Sobol' indices as bars, one panel per output.

Drawn on matplotlib's object interface (:func:`lineanalog.plotting.pyplot`'s ``subplots`` makes a
:class:`matplotlib.figure.Figure` without pyplot): no pyplot state and no change of the global backend, so it can be
called from any program; the PNG is written by the figure's own canvas.
"""

from __future__ import annotations

import numpy as np

from lineanalog.plotting import figure_for, plain, save
from lineanalog.plotting import title as _title

__all__ = ["sobol_figure"]


def sobol_figure(indices, path=None, *, title: str = "", fig=None):
    """First-order and total Sobol' indices with their confidence intervals, as horizontal bars.

    Parameters
    ----------
    indices : list of SobolIndices
        One panel each (:class:`lineanalog.study.sensitivity.SobolIndices`), parameters in the order of the
        first one's total index, largest at the top.
    path : str or path, optional
        The PNG written (and the formats of :func:`lineanalog.plotting.saving` beside it); none: not saved.
    title : str
        Above the panels (wrapped to the figure's width).
    fig : matplotlib Figure or SubFigure, optional
        Drawn into; default a new figure.

    Returns
    -------
    matplotlib.figure.Figure
    """
    indices = list(indices)
    if not indices:
        raise ValueError("no Sobol' indices to draw")
    names = list(indices[0].parameters)
    order = np.argsort(-np.asarray(indices[0].total), kind="stable")[::-1]  # largest at the top
    height = 0.38
    rows = np.arange(len(names))
    fig = figure_for(fig, (4.2 * len(indices) + 1.6, 0.45 * len(names) + 2.0))
    axes = fig.subplots(1, len(indices), sharey=True, squeeze=False)[0]
    for ax, s in zip(axes, indices):
        first, total = np.asarray(s.first)[order], np.asarray(s.total)[order]
        first_conf, total_conf = np.asarray(s.first_conf)[order], np.asarray(s.total_conf)[order]
        ax.barh(rows + height / 2, total, height, xerr=total_conf, color="#4c72b0", ecolor="0.25", capsize=2,
                label="total (ST)")
        ax.barh(rows - height / 2, first, height, xerr=first_conf, color="#dd8452", ecolor="0.25", capsize=2,
                label="first order (S1)")
        ax.axvline(0.0, color="k", lw=0.6)
        ax.set_xlim(min(-0.05, float(np.min(first - first_conf)) - 0.02),
                    max(1.0, float(np.max(total + total_conf)) + 0.02))
        ax.set_xlabel("Sobol' index (share of the variance)")
        ax.set_title(plain(s.output), fontsize=10)
        ax.grid(True, axis="x", alpha=0.3)
    axes[0].set_yticks(rows, [plain(names[j]) for j in order], fontsize=9)
    axes[0].set_ylabel("parameter")
    axes[0].legend(fontsize=8, loc="lower right")
    level = f"{100 * indices[0].confidence:g} %"
    _title(fig, (title + " — " if title else "") + f"Saltelli N = {indices[0].base_samples}, bars ± {level} "
           "bootstrap interval", 10)
    save(fig, path)
    return fig
