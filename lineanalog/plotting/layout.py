"""A fixed layout: a column of axes placed from the measured sizes of the texts around them, so that a figure is
drawn once.

Constrained layout finds those sizes by drawing the figure without rendering it before the real draw: on the
figures of ``lineanalog run`` that first pass made every tick, tick label and legend entry and took nearly half of
the figures' time.  Here only the texts that decide the margins are measured, with the Agg renderer's font metrics
(no artist is drawn): the tick labels the locators will place, the axis labels, the titles, the offset texts.
Texts are plain (no mathtext): units and powers of ten in Unicode (:func:`unit_glyphs`, :func:`power_text`), so
mathtext's parser, built on a process's first mathtext, is not built (benchmarks/README.md, figure_speed.py).
"""

from __future__ import annotations

import functools

import numpy as np

__all__ = ["Ruler", "unit_glyphs", "glyph_label", "power_text", "decade_ticks", "ticks_in_view", "place_column"]

_SUPERSCRIPT = str.maketrans("0123456789-+", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻⁺")

PAD = 0.06
"""Inches of white space kept between any text and the figure's edge (constrained layout's default pad, 0.04 in,
and a little more: the measured line heights are rounded)."""


def unit_glyphs(unit: str) -> str:
    """A unit spelt as lineanalog spells it (``dyn*s/cm^5``) in Unicode: products with a centred dot, powers in
    superscript digits (DejaVu Sans, matplotlib's font, has all of them).

    >>> unit_glyphs("dyn*s/cm^5")
    'dyn·s/cm⁵'
    >>> unit_glyphs("m^(-1)")
    'm⁻¹'
    """
    import re

    text = re.sub(r"\^\(?(-?\d+)\)?", lambda m: m.group(1).translate(_SUPERSCRIPT), str(unit))
    return text.replace("*", "·")


def glyph_label(quantity: str, unit: str | None = None) -> str:
    """An axis label ``quantity (unit)`` in plain text, the unit in Unicode (:func:`unit_glyphs`).

    >>> glyph_label("|P|", "dyn/cm^2")
    '|P| (dyn/cm²)'
    """
    return quantity if not unit or unit == "1" else f"{quantity} ({unit_glyphs(unit)})"


def power_text(value: float) -> str:
    """A tick label of a log axis: ``10⁸`` at a power of ten, ``2×10⁷`` between (what matplotlib's log formatter
    writes in mathtext, in Unicode).

    >>> power_text(1e8), power_text(2e-3), power_text(1.0)
    ('10⁸', '2×10⁻³', '10⁰')
    """
    if not np.isfinite(value) or value <= 0.0:
        return ""
    exponent = int(np.floor(np.log10(value) + 1e-9))
    mantissa = value / 10.0 ** exponent
    power = "10" + str(exponent).translate(_SUPERSCRIPT)
    return power if abs(mantissa - 1.0) < 1e-6 else f"{mantissa:.3g}×{power}"


def decade_ticks(axis) -> None:
    """Ticks of a log ``axis`` labelled by :func:`power_text`: at the powers of ten, minor ticks between
    unlabelled; when the view holds fewer than two powers of ten, at 1, 2 and 5 times them."""
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    low, high = sorted(axis.get_view_interval())
    decades = np.log10(high / low) if low > 0.0 else np.inf
    whole = np.floor(np.log10(high)) - np.ceil(np.log10(low)) + 1 if low > 0.0 else 2
    if whole < 2 and decades < 2:
        axis.set_major_locator(LogLocator(base=10, subs=(1.0, 2.0, 5.0)))
    axis.set_major_formatter(FuncFormatter(lambda value, _: power_text(value)))
    axis.set_minor_formatter(NullFormatter())


def ticks_in_view(*axes) -> None:
    """Each axis of ``axes`` (their x and y axes) keeps only the ticks inside its view: matplotlib's locators
    return a tick or a decade beyond each end, and a tick (two lines, two texts, a grid line) is made for each
    though only those inside are drawn (a quarter of the ticks of the ``run`` figures, about a ms each)."""
    for ax in axes:
        for axis in (ax.xaxis, ax.yaxis):
            for get, put in ((axis.get_major_locator, axis.set_major_locator),
                             (axis.get_minor_locator, axis.set_minor_locator)):
                if not getattr(get(), "in_view", False):  # (shared axes share their locators)
                    put(_in_view_class()(get()))


@functools.cache
def _in_view_class():
    from matplotlib.ticker import Locator

    class InView(Locator):
        """A locator's ticks within the axis' view."""

        in_view = True

        def __init__(self, base):
            self.base = base

        def set_axis(self, axis):
            super().set_axis(axis)
            self.base.set_axis(axis)

        def __call__(self):
            low, high = sorted(self.axis.get_view_interval())
            slack = 1e-10 * max(abs(low), abs(high), 1e-300)  # ticks on the limits, rounded
            return [v for v in self.base() if low - slack <= v <= high + slack]

        def tick_values(self, vmin, vmax):
            return self.base.tick_values(vmin, vmax)

        def view_limits(self, vmin, vmax):
            return self.base.view_limits(vmin, vmax)

        def nonsingular(self, v0, v1):
            return self.base.nonsingular(v0, v1)

    return InView


class Ruler:
    """Sizes in inches of texts as the Agg renderer will draw them on ``figure`` (its canvas becomes an Agg
    canvas; saving in another format still switches to that format's canvas)."""

    def __init__(self, figure):
        from matplotlib.backends.backend_agg import FigureCanvasAgg

        root = figure.figure if hasattr(figure, "figure") and figure.figure is not None else figure
        canvas = root.canvas if isinstance(root.canvas, FigureCanvasAgg) else FigureCanvasAgg(root)
        self.renderer, self.dpi = canvas.get_renderer(), root.dpi
        self._known = {}

    def size(self, text, fontsize, linespacing=1.2) -> tuple:
        """(width, height) of ``text`` (lines split at ``\\n``) at ``fontsize`` points; (0, 0) for no text."""
        lines = str(text).split("\n") if text else []
        if not lines:
            return 0.0, 0.0
        line = self._width_height(("lp", fontsize))[1]
        return (max(self._width_height((t, fontsize))[0] for t in lines),
                line * (1.0 + linespacing * (len(lines) - 1)))

    def _width_height(self, key) -> tuple:
        if key not in self._known:
            from matplotlib.font_manager import FontProperties

            text, fontsize = key
            width, height, _ = self.renderer.get_text_width_height_descent(text, FontProperties(size=fontsize),
                                                                             ismath=False)
            self._known[key] = (width / self.dpi, height / self.dpi)
        return self._known[key]

    def wrap(self, text, width, fontsize) -> str:
        """``text`` broken at spaces into lines at most ``width`` inches wide at ``fontsize`` points (a word
        longer than that on a line of its own), balanced: a paragraph that needs k lines is broken at the
        narrowest width that still gives k lines (no last line of one word under a long one).  Existing line
        breaks are kept.  A line's width is taken as the sum of its words' and spaces' (kerning across a space
        ignored: a fraction of a point)."""
        space = self._width_height(("a a", fontsize))[0] - self._width_height(("aa", fontsize))[0]

        def lines(words, widths, limit):
            out, line, used = [], [], 0.0
            for word, wide in zip(words, widths):
                if line and used + space + wide > limit:
                    out.append(" ".join(line))
                    line, used = [word], wide
                else:
                    used += (space if line else 0.0) + wide
                    line.append(word)
            return out + [" ".join(line)]

        paragraphs = []
        for paragraph in str(text).split("\n"):
            words = paragraph.split(" ")
            widths = [self._width_height((word, fontsize))[0] if word else 0.0 for word in words]
            count = len(lines(words, widths, width))
            low, high = min(max(widths), width), width
            for _ in range(20):  # bisection to 2^-20 of the range: far below a glyph
                middle = 0.5 * (low + high)
                low, high = (low, middle) if len(lines(words, widths, middle)) == count else (middle, high)
            paragraphs.append("\n".join(lines(words, widths, high)))
        return "\n".join(paragraphs)


def _points(name) -> float:
    import matplotlib as mpl
    from matplotlib.font_manager import FontProperties

    return FontProperties(size=mpl.rcParams[name]).get_size_in_points()


def _tick_labels(axis) -> list:
    """The major tick labels ``axis`` will draw: its locator's ticks within the view, formatted (the same calls
    the draw makes; no tick artist is made)."""
    low, high = sorted(axis.get_view_interval())
    slack = 1e-10 * max(abs(low), abs(high), 1e-300)  # ticks the locator puts on the limits, rounded
    locs = [v for v in axis.get_majorticklocs() if low - slack <= v <= high + slack]
    return [(v, t) for v, t in zip(locs, axis.get_major_formatter().format_ticks(locs)) if t]


def place_column(fig, axes, *, top=0.0, right=0.0, ruler=None) -> None:
    """Place ``axes`` (one column, sharing x, the last one's x axis labelled; data, scales, limits, labels and
    titles set) on ``fig``: margins from the measured tick labels, axis labels, titles and offset texts, then
    ``top`` inches above (a figure title) and ``right`` beside (a legend); panels of equal height.  ``ruler``:
    the figure's :class:`Ruler` (its measures are kept), or a new one."""
    import matplotlib as mpl

    ruler = ruler or Ruler(fig)
    width, height = fig.get_size_inches()
    size, tick_pt = _points("ytick.labelsize"), (mpl.rcParams["ytick.major.size"] + mpl.rcParams["ytick.major.pad"])
    left = 0.0
    above = []
    for ax in axes:
        labels = _tick_labels(ax.yaxis)
        ticks = max([ruler.size(t, size)[0] for _, t in labels] or [0.0])
        _, label = ruler.size(ax.get_ylabel(), ax.yaxis.label.get_fontsize())
        left = max(left, label + ax.yaxis.labelpad / 72.0 + ticks + tick_pt / 72.0)
        _, caption = ruler.size(ax.get_title(), ax.title.get_fontsize())
        _, offset = ruler.size(ax.yaxis.get_major_formatter().get_offset(), size)
        above.append(max(caption + mpl.rcParams["axes.titlepad"] / 72.0 if caption else 0.0, offset + 2.0 / 72.0))
    last = axes[-1]
    xsize, xtick_pt = _points("xtick.labelsize"), mpl.rcParams["xtick.major.size"] + mpl.rcParams["xtick.major.pad"]
    xlabels = _tick_labels(last.xaxis)
    _, xticks = max([ruler.size(t, xsize) for _, t in xlabels] or [(0.0, 0.0)], key=lambda s: s[1])
    _, xlabel = ruler.size(last.get_xlabel(), last.xaxis.label.get_fontsize())
    bottom = PAD + xlabel + last.xaxis.labelpad / 72.0 + xticks + xtick_pt / 72.0
    left += PAD
    # the first and last x tick labels are centred on their ticks: they may reach past the axes' ends
    low, high = last.get_xlim()
    span = width - left - right - PAD
    for value, text in xlabels[:1] + xlabels[-1:]:
        half = 0.5 * ruler.size(text, xsize)[0]
        u = (value - low) / (high - low) if high != low else 0.5
        u = 1.0 - u if last.xaxis.get_inverted() else u
        if u < 0.5:
            left = max(left, PAD + half - u * span)
            span = width - left - right - PAD
        else:
            span = min(span, (width - right - PAD - half - left) / u)
    gap = 0.1  # inches between a panel and the title of the next (its x tick labels are hidden: shared x)
    free = height - top - PAD - bottom - sum(above) - gap * (len(axes) - 1)
    panel = free / len(axes)
    y = height - top - PAD
    for ax, room in zip(axes, above):
        y -= room + panel
        ax.set_position([left / width, y / height, span / width, panel / height])
        y -= gap
