"""Figures.  The only package that imports matplotlib, one module per job, on its object API (no backend is chosen:
figures are made and saved without pyplot).

Every figure function draws into a given axes or figure (``ax=``/``fig=``, a Figure or SubFigure) or a new
constrained-layout figure (the two figures of ``lineanalog run``: one placed by :mod:`lineanalog.plotting.layout`,
drawn once), saves it only when given a path, and returns the figure.  The helpers here are shared
by all of them: :func:`save` and :func:`saving` (PNG, plus the vector formats of ``--format``), :func:`label` and
:func:`unit_text` (units in mathtext), :func:`title` (wrapped to the width available), :func:`draw_lines` (many
curves: equal ones once, coloured by group, a legend outside), :func:`colour_scale` (a map that fits the data).

May import every layer up to :mod:`lineanalog.analysis`; never reports or commands.
"""

from __future__ import annotations

import contextlib
import contextvars
import re
import textwrap
from pathlib import Path

from lineanalog._collector import paused

__all__ = ["pyplot", "plain", "FORMATS", "parse_formats", "saving", "save", "outputs", "collector_paused",
           "figure_for", "axes_for", "unit_text", "label", "wrap", "title", "log_ticks", "draw_lines", "colour_scale"]


class _Figures:
    """What the figure modules used of ``matplotlib.pyplot``, without pyplot: figures made directly from
    :class:`matplotlib.figure.Figure`, saved by their own canvas, so nothing selects a backend (a notebook that
    imports lineanalog keeps its inline backend) and no figure is kept by pyplot's registry."""

    @property
    def cm(self):
        import matplotlib.cm

        return matplotlib.cm

    @staticmethod
    def subplots(nrows=1, ncols=1, *, figsize=None, constrained_layout=False, sharex=False, sharey=False,
                 gridspec_kw=None, **options):
        """As ``pyplot.subplots``: (figure, axes)."""
        from matplotlib.figure import Figure

        figure = Figure(figsize=figsize, layout="constrained" if constrained_layout else None)
        axes = figure.subplots(nrows, ncols, sharex=sharex, sharey=sharey, gridspec_kw=gridspec_kw, **options)
        return figure, axes

    @staticmethod
    def close(figure) -> None:
        """Nothing to do: pyplot never held the figure; its memory goes with the last reference."""


def pyplot() -> _Figures:
    """The figure factory of the plotting modules (``subplots``, ``close``, ``cm``), on matplotlib's object API."""
    return _Figures()


def plain(text) -> str:
    r"""``text`` drawn as written.  matplotlib reads a text with two ``$`` as mathtext (a title such as
    ``cost $\alpha^{$`` fails to draw at all), so every text taken from a netlist or a data file (titles, vessel,
    node and site names, file names) goes through here: each ``$`` is escaped, and is drawn as a dollar sign.  Tabs
    and carriage returns, which no font draws, become spaces.

    >>> plain("US$ 5 and $10")
    'US\\$ 5 and \\$10'
    """
    return str(text).replace("$", r"\$").replace("\t", " ").replace("\r", " ")


# --- saving: PNG always, vector formats on request --------------------------------------------------------------

FORMATS = ("png", "svg", "pdf")
"""The file formats a figure can be saved in; PNG is always written, the others on request (``--format``)."""

_formats = contextvars.ContextVar("lineanalog_figure_formats", default=("png",))


def parse_formats(values) -> tuple:
    """The formats asked for: each of ``values`` one name or a comma list (``["svg", "png,pdf"]``); PNG first and
    always.  An unknown name is a :class:`~lineanalog.errors.LineanalogError` listing the known ones."""
    from lineanalog.errors import LineanalogError

    asked = ["png"]
    for value in values or ():
        for name in str(value).split(","):
            name = name.strip().lower().lstrip(".")
            if not name:
                continue
            if name not in FORMATS:
                raise LineanalogError(f"--format: unknown figure format '{name}'; expected one of: "
                                      + ", ".join(FORMATS))
            asked.append(name)
    return tuple(dict.fromkeys(asked))


@contextlib.contextmanager
def saving(formats=("png",)):
    """Within this block, :func:`save` writes every figure in each of ``formats`` (see :func:`parse_formats`)."""
    token = _formats.set(parse_formats(formats))
    try:
        yield
    finally:
        _formats.reset(token)


def outputs(path) -> list:
    """The files :func:`save` writes for ``path`` in the current formats: ``path`` itself (PNG unless its suffix
    names another format) and the other formats beside it (``a.png`` -> ``a.png``, ``a.svg`` ...)."""
    path = Path(path)
    known = path.suffix[1:].lower() in FORMATS
    others = [path.with_suffix(f".{name}") if known else Path(f"{path}.{name}") for name in _formats.get()]
    return list(dict.fromkeys([path] + [p for p in others if known or p.suffix != ".png"]))


def _format_of(path: Path) -> str:
    name = path.suffix[1:].lower()
    return name if name in FORMATS else "png"


def save(figure, path, dpi: int = 120, *, compress_level: int = 6) -> list:
    """Write ``figure`` to ``path`` (PNG, or the format its suffix names) and beside it in the other formats of
    the enclosing :func:`saving`; returns the paths written.  ``path`` None writes nothing.  ``compress_level``
    is zlib's for the PNG (lossless at every level: 1 encodes a figure of many lines in about half the time of
    the default 6, for a file some 10 % larger)."""
    if path is None:
        return []
    written = outputs(path)
    for target in written:
        fmt = _format_of(target)
        extra = {"pil_kwargs": {"compress_level": compress_level}} if fmt == "png" else {}
        figure.savefig(target, dpi=dpi, format=fmt, metadata=_metadata(fmt), **extra)
    return written


def _metadata(fmt):
    # no creation date in vector files: the same figure gives the same bytes (docs diffs stay meaningful)
    return {"svg": {"Date": None}, "pdf": {"CreationDate": None}}.get(fmt)


def collector_paused():
    """Within this block Python's cyclic garbage collector does not run (:func:`lineanalog._collector.paused`;
    reference counting frees as usual, the cycles left are collected after the block).  matplotlib makes thousands
    of small objects in reference cycles (artists and their transforms) for one figure, and every full collection
    they trigger walks every object of the process (after a solve ~2e5: numba, scipy, the network): 0.1–0.2 s of a
    ``lineanalog run``'s figures.  Also a decorator (``@collector_paused()``)."""
    return paused()


# --- figures and axes given or made ----------------------------------------------------------------------------

def figure_for(fig=None, figsize=(7.0, 5.0), layout="constrained", dpi=None):
    """``fig`` when given (a :class:`~matplotlib.figure.Figure` or a subfigure), else a new figure of ``figsize``
    inches with ``layout`` (constrained; None for a figure placed by :mod:`lineanalog.plotting.layout`) and
    ``dpi`` (matplotlib's default when None)."""
    if fig is not None:
        return fig
    from matplotlib.figure import Figure

    return Figure(figsize=figsize, layout=layout, dpi=dpi)


def axes_for(ax=None, figsize=(7.0, 5.0)):
    """(figure, axes): ``ax`` and its figure when given, else a new figure with one axes."""
    if ax is not None:
        return ax.figure, ax
    fig = figure_for(None, figsize)
    return fig, fig.add_subplot()


# --- text: units, wrapped titles ------------------------------------------------------------------------------

def unit_text(unit: str) -> str:
    r"""A unit spelt as lineanalog spells it (``dyn*s/cm^5``), typeset in mathtext: products with a centred dot,
    powers raised (``dyn$\cdot$s/cm$^{5}$``).

    >>> unit_text("dyn*s/cm^5")
    'dyn$\\cdot$s/cm$^{5}$'
    >>> unit_text("mmHg")
    'mmHg'
    """
    text = str(unit).replace("$", r"\$")
    text = re.sub(r"\^\(?(-?\d+)\)?", r"$^{\1}$", text)
    return text.replace("*", r"$\cdot$")


def label(quantity: str, unit: str | None = None) -> str:
    """An axis label: ``quantity (unit)`` with the unit typeset (:func:`unit_text`); the quantity is drawn as
    given (it may hold mathtext)."""
    return quantity if not unit or unit == "1" else f"{quantity} ({unit_text(unit)})"


def wrap(text: str, width_inches: float, fontsize: float = 10.0) -> str:
    """``text`` broken into lines that fit ``width_inches`` at ``fontsize`` points: an average glyph of the
    default font (DejaVu Sans) is about 0.55 em wide; 0.6 em is assumed, so lines are a little short rather than
    cut.  Existing line breaks are kept."""
    columns = max(12, int(width_inches * 72.0 / (0.6 * fontsize)))
    return "\n".join(textwrap.fill(line, columns) if line else "" for line in str(text).split("\n"))


def title(target, text: str, fontsize: float = 10.0, *, literal: bool = True):
    """Set a title that never runs off the figure: on an axes its title, on a figure (or subfigure) its suptitle,
    wrapped to the width available.  ``literal`` texts (from a netlist) are drawn as written (:func:`plain`)."""
    text = plain(text) if literal else str(text)
    if hasattr(target, "set_title"):
        return target.set_title(wrap(text, _inches(target)[0], fontsize), fontsize=fontsize)
    width = _inches(target)[0]
    # a legend outside on the right: the title centred over the rest
    beside = min(getattr(target, "_lineanalog_legend_width", 0.0), 0.45 * width)
    return target.suptitle(wrap(text, width - beside, fontsize), fontsize=fontsize,
                           x=0.5 * (width - beside) / width)


def _inches(artist) -> tuple:
    """(width, height) in inches of a figure, subfigure or axes, from its bounding box on the canvas."""
    box, dpi = artist.bbox, artist.figure.dpi
    return box.width / dpi, box.height / dpi


def log_ticks(ax) -> None:
    """Log axes over less than two decades labelled in plain numbers at 1, 2 and 5 times the powers of ten (1, 2, 3,
    4, 6, 8 within one decade), minor ticks unlabelled: there matplotlib labels every minor tick (2×10⁻¹,
    3×10⁻¹ …) and they overlap."""
    import numpy as np
    from matplotlib.ticker import FuncFormatter, LogLocator, NullFormatter

    for axis, limits in ((ax.xaxis, ax.get_xlim()), (ax.yaxis, ax.get_ylim())):
        low, high = sorted(limits)
        if axis.get_scale() == "log" and low > 0 and np.log10(high / low) < 2.0:
            subs = (1.0, 2.0, 3.0, 4.0, 6.0, 8.0) if np.log10(high / low) < 1.0 else (1.0, 2.0, 5.0)
            axis.set_major_locator(LogLocator(base=10, subs=subs))
            axis.set_major_formatter(FuncFormatter(lambda value, _: f"{value:g}"))
            axis.set_minor_formatter(NullFormatter())



# --- many lines: mirror pairs once, colour by group, a legend outside --------------------------------------------

_STYLES = ("-", "--", ":", "-.")


def same_curves(curves) -> list:
    """For each curve, the index of the first earlier curve equal to it to rounding (or its own index): mirror
    branches of a symmetric tree give equal results, and are drawn once.  Equal means every sample within
    1e-9 of the curve's largest magnitude: the solves' rounding (n·eps·condition, ~1e-12 for these networks) is
    far below, and a physical difference (a 0.1 % change of one vessel) far above."""
    import numpy as np

    first = []
    for i, curve in enumerate(curves):
        curve = np.asarray(curve)
        scale = float(np.max(np.abs(curve))) if curve.size else 0.0
        match = i
        for j in dict.fromkeys(first):
            other = np.asarray(curves[j])
            if other.shape == curve.shape and np.all(np.abs(other - curve) <= 1e-9 * max(scale, 1e-300)):
                match = j
                break
        first.append(match)
    return first


_SIDES = re.compile(r"^(r|l|right|left)\b\.?\s*|\s*\b(r|l|right|left)\b\.?", re.IGNORECASE)


def merged_label(names) -> str:
    """One legend entry for curves drawn once.

    ``L./R. Femoral`` for mirror names, ``a = b`` for two others, ``a (+2 equal)`` when longer.
    """
    names = [str(n) for n in names]
    if len(names) == 1:
        return names[0]
    bare = [_SIDES.sub(" ", n).strip() for n in names]
    if len(set(bare)) == 1 and len(set(names)) == len(names):
        sides = [n[:len(n) - len(n.lstrip())] or m.group(0).strip() for n in names
                 for m in [_SIDES.search(n)] if m] if all(_SIDES.search(n) for n in names) else []
        if len(sides) == len(names):
            return "/".join(sorted(dict.fromkeys(sides))) + " " + bare[0]
    text = " = ".join(names)
    return text if len(text) <= 48 else f"{names[0]} (+{len(names) - 1} equal)"


def mirror_note(labels, first) -> str:
    """The note under a figure whose equal curves were drawn once: ``right = left, drawn once`` when the merged
    names differ only by a side (``R.``/``L.``, ``right``/``left``), else how many were merged."""
    merged = [(labels[j], labels[i]) for i, j in enumerate(first) if i != j]
    if not merged:
        return ""
    mirrored = sum(_SIDES.sub(" ", a).strip() == _SIDES.sub(" ", b).strip() and a != b for a, b in merged)
    parts = [f"right = left, drawn once ({mirrored} mirror pair{'s' if mirrored > 1 else ''})"] if mirrored else []
    if len(merged) > mirrored:
        parts.append(f"{len(merged) - mirrored} more equal to another, drawn once (named together)")
    return "; ".join(parts)


def draw_lines(axes, x, ys, labels, *, groups=None, lw=1.1, first=None, collect=False):
    """Draw one line per curve on each axes of ``axes`` (``ys[k]`` is a list of curves for ``axes[k]``; ``x`` one
    array for all, or one per curve): curves equal to an earlier one on every axes are drawn once, with both
    names in the label; with more than ten curves, one colour per group (``groups[i]``, e.g. the branch a
    terminal's path leaves by) and line styles within it.  Returns (handles, labels, note) for a legend.

    ``collect``: each axes' lines as one :class:`~matplotlib.collections.LineCollection` (one segment per
    curve, in the same colours, styles and order; the handles are proxy lines): one artist to draw instead of
    one per curve."""
    import numpy as np
    from matplotlib import colormaps
    from matplotlib.collections import LineCollection
    from matplotlib.lines import Line2D

    n = len(labels)
    if first is None:
        stacked = [np.concatenate([np.ravel(np.asarray(panel[i])) for panel in ys]) for i in range(n)]
        first = same_curves(stacked)
    kept = [i for i in range(n) if first[i] == i]
    names = {i: plain(merged_label([labels[k] for k in range(n) if first[k] == i])) for i in kept}
    if len(kept) <= 10:
        colours = {i: colormaps["tab10"](k % 10) for k, i in enumerate(kept)}
        styles = {i: "-" for i in kept}
    else:
        keys = list(dict.fromkeys(groups[i] for i in kept)) if groups is not None else None
        if keys is not None and len(keys) < len(kept):
            table = colormaps["tab10" if len(keys) <= 10 else "tab20"]
            within = {}
            colours, styles = {}, {}
            for i in kept:
                g = keys.index(groups[i])
                colours[i] = table(g % table.N)
                styles[i] = _STYLES[within.get(g, 0) % len(_STYLES)]
                within[g] = within.get(g, 0) + 1
        else:
            table = colormaps["tab20"]
            colours = {i: table(k % 20) for k, i in enumerate(kept)}
            styles = {i: _STYLES[(k // 20) % len(_STYLES)] for k, i in enumerate(kept)}
    by_group = groups is not None and len(kept) > MAX_LEGEND
    if by_group:  # too many for a legend of lines: one colour and one entry per group
        keys = list(dict.fromkeys(groups[i] for i in kept))
        table = colormaps["tab10" if len(keys) <= 10 else "tab20"]
        colours = {i: table(keys.index(groups[i]) % table.N) for i in kept}
        styles = {i: "-" for i in kept}
    handles = []
    for ax, panel in zip(axes, ys):
        handles = []
        if collect:
            segments = [np.column_stack([x[i] if isinstance(x, (list, tuple)) else x, panel[i]]) for i in kept]
            ax.add_collection(LineCollection(segments, colors=[colours[i] for i in kept], linewidths=lw,
                                             linestyles=[styles[i] for i in kept]))
            ax.autoscale_view()
            continue
        for i in kept:
            xi = x[i] if isinstance(x, (list, tuple)) else x
            (line,) = ax.plot(xi, panel[i], styles[i], color=colours[i], lw=lw, label=names[i])
            handles.append(line)
    if collect:
        handles = [Line2D([], [], linestyle=styles[i], color=colours[i], lw=lw, label=names[i]) for i in kept]
    if by_group:
        first_of = {}
        for handle, i in zip(handles, kept):
            first_of.setdefault(groups[i], handle)
        counts = {g: sum(groups[i] == g for i in kept) for g in first_of}
        return list(first_of.values()), [f"{plain(g)} ({counts[g]})" for g in first_of], mirror_note(labels, first)
    return handles, [names[i] for i in kept], mirror_note(labels, first)


MAX_LEGEND = 40
"""More curves than this get one legend entry per group (region), not one per curve."""


def outside_legend(fig, handles, labels, *, title=None, fontsize=6.5):
    """A legend to the right of the axes (constrained layout makes room), in as many columns as its height
    needs."""
    height = _inches(fig)[1] * 72.0
    rows = max(4, int(0.85 * height / (1.45 * fontsize)) - (2 if title else 0))
    ncol = max(1, -(-len(labels) // rows))
    legend = fig.legend(handles, labels, loc="outside right upper", fontsize=fontsize, ncol=ncol, title=title,
                        title_fontsize=fontsize, frameon=False)
    # its width, estimated (no renderer is needed): glyphs ~0.55 em, a 2 em handle and 1.5 em of padding a column
    longest = max([len(str(t)) for t in labels] + [len(line) for line in str(title or "").split("\n")])
    fig._lineanalog_legend_width = ncol * (0.55 * longest + 3.5) * fontsize / 72.0
    return legend


def branch_groups(network, terminals) -> dict:
    """Terminal node -> the region its path belongs to: the first vessel on the path from the source whose
    subtree holds at most a sixth of the terminals (at least two), e.g. 'R. Subclavian I' for the right arm."""
    paths = {t: [vessel.name for vessel, _ in network.path_segments(t)] for t in terminals}
    below = {}
    for path in paths.values():
        for name in dict.fromkeys(path):
            below[name] = below.get(name, 0) + 1
    limit = max(2, -(-len(terminals) // 6))
    return {t: next((name for name in path if below[name] <= limit), path[-1] if path else "")
            for t, path in paths.items()}


def vessel_regions(network) -> dict:
    """Vessel name -> its region (:func:`branch_groups`): the one region of every terminal below it, or
    ``trunk`` for a vessel that feeds several (the aorta)."""
    terminals = list(network.terminal_nodes)
    regions = branch_groups(network, terminals)
    seen = {}
    for t in terminals:
        for vessel, _ in network.path_segments(t):
            seen.setdefault(vessel.name, set()).add(regions[t])
    return {v.name: (next(iter(seen[v.name])) if len(seen.get(v.name, ())) == 1 else "trunk")
            for v in network.vessels}


def terminal_vessel(network, node) -> str:
    """The name of the vessel ending at terminal (or source) ``node``; the node's name if none."""
    at = network.vessels_at(node)
    return at[0][0].name if at else str(node)


def colour_scale(values, *, sequential="viridis", diverging="RdBu_r") -> dict:
    """``cmap``, ``vmin`` and ``vmax`` for data ``values``: a diverging map symmetric about zero when they change
    sign substantially (the smaller side reaching at least 5 % of the larger), else a sequential map over the
    data's range (one-signed data, or a front's ringing a little past zero, which a symmetric scale would squeeze
    into half the colours)."""
    import warnings

    import numpy as np

    values = np.asarray(values, dtype=float)
    if values.size == 0:
        return {"cmap": sequential, "vmin": 0.0, "vmax": 1.0}
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", RuntimeWarning)  # an all-NaN array: handled below
        low, high = float(np.nanmin(values)), float(np.nanmax(values))
    if not (np.isfinite(low) and np.isfinite(high)):  # rare: infinities or no number at all; one slow pass
        finite = values[np.isfinite(values)]
        if finite.size == 0:
            return {"cmap": sequential, "vmin": 0.0, "vmax": 1.0}
        low, high = float(finite.min()), float(finite.max())
    if low < 0.0 < high and min(-low, high) >= 0.05 * max(-low, high):
        limit = max(-low, high)
        return {"cmap": diverging, "vmin": -limit, "vmax": limit}
    if low == high:
        low, high = low - 0.5 * (abs(low) or 1.0), high + 0.5 * (abs(high) or 1.0)
    return {"cmap": sequential if high > -low else sequential + "_r", "vmin": low, "vmax": high}
