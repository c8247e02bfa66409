"""Figure of ``lineanalog reflect``: |Γ| and phase over frequency at every junction, joint and terminal."""

from __future__ import annotations

import numpy as np

from lineanalog.plotting import plain, pyplot

__all__ = ["reflection_figure"]


def reflection_figure(study, path, max_sites: int = 8):
    """Γ from theory (lines), measured with matched daughters (markers) and in the real network (dashed).

    The ``max_sites`` sites with the largest |Γ| are drawn in colour and named; the others in grey.
    """
    plt = pyplot()
    ranking = study.ranking()
    shown = ranking[:max_sites]
    fig, (top, bottom) = plt.subplots(2, 1, sharex=True, figsize=(8, 7), constrained_layout=True)
    f = study.f
    for site in ranking[max_sites:]:
        top.plot(f, np.abs(study.theory[site.node]), color="0.75", lw=0.8)
    colours = plt.cm.tab10(np.arange(len(shown)) % 10)
    stride = max(1, f.size // 20)
    for colour, site in zip(colours, shown):
        theory = study.theory[site.node]
        label = plain(f"{site.node} ({site.role}, from '{site.incident}')")
        top.plot(f, np.abs(theory), "-", color=colour, lw=1.6, label=label)
        top.plot(f[::stride], np.abs(study.matched[site.node][::stride]), "o", color=colour, ms=4, mfc="none")
        top.plot(f, np.abs(study.network_measured[site.node]), "--", color=colour, lw=0.9)
        bottom.plot(f, np.degrees(np.angle(theory)), "-", color=colour, lw=1.6)
        bottom.plot(f[::stride], np.degrees(np.angle(study.matched[site.node][::stride])), "o", color=colour,
                    ms=4, mfc="none")
        bottom.plot(f, np.degrees(np.angle(study.network_measured[site.node])), "--", color=colour, lw=0.9)
    top.axhline(study.threshold, color="k", lw=0.7, ls=":")
    top.text(f[-1], study.threshold, f" well matched below |Γ| = {study.threshold:g}", fontsize=7, ha="right",
             va="bottom")
    top.set_ylabel("|Γ|")
    top.set_ylim(0, max(1.05, 1.05 * max(np.max(np.abs(v)) for v in study.network_measured.values())))
    top.grid(True, alpha=0.3)
    top.legend(fontsize=7, title="line: theory (eq. 6 generalised); o: measured, matched daughters; "
                                 "dashed: measured in the network", title_fontsize=7)
    bottom.set_ylabel("phase of Γ (deg)")
    bottom.set_xlabel("frequency (Hz)")
    bottom.grid(True, alpha=0.3)
    top.set_title(plain(f"Reflection coefficients — {study.network.title}"[:100]), fontsize=10)
    fig.savefig(path, dpi=120)
    plt.close(fig)
