"""The page of ``lineanalog report``: one self-contained HTML file about one network.

:func:`build_report` solves the network (its netlist frequencies, with the discretisation error estimate), its
periodic steady state for an inflow over one beat (the netlist's own, else the bundled generic aortic inflow), the
haemodynamic indices (:mod:`lineanalog.analysis.indices`) and the reflection study
(:mod:`lineanalog.analysis.reflection`), and renders them with :func:`render_html`: the drawing of the tree
(:func:`lineanalog.plotting.tree.network_figure`, coloured by the pulse pressure), Z_in, the waveforms at the
netlist's named sites, the indices and reflection tables, the netlist's title and description, the solver and the
error estimate.

The page loads nothing: every figure is inline SVG written by matplotlib, the styles are one inline ``<style>``
and the page has no script at all.  Its Content-Security-Policy (``default-src 'none'``, inline styles and
``data:`` images only) makes a browser refuse any request, and any script, should one ever get in.  Hovering a
vessel of the drawing shows its values (an SVG ``<title>``, the browser's own tooltip, so no script is needed).

Netlist text is data, never markup: every name, title and description goes through :func:`html.escape`, and the
JSON data block (``<script type="application/json" id="lineanalog-data">``, which a browser does not run) has
``<``, ``>`` and ``&`` written as ``\\u003c``, ``\\u003e`` and ``\\u0026``, so no text can close the block.
"""

from __future__ import annotations

import html
import io
import json
import math
import re
from dataclasses import dataclass, field

import numpy as np

from lineanalog.model import units

__all__ = ["CONTENT_SECURITY_POLICY", "HtmlReport", "build_report", "render_html", "write_report", "json_for_script",
           "svg_of", "wide_enough", "PLOT_INCHES"]

CONTENT_SECURITY_POLICY = ("default-src 'none'; style-src 'unsafe-inline'; img-src data:; base-uri 'none'; "
                           "form-action 'none'")
"""The page's policy: nothing from the network, no script; inline styles (matplotlib's SVG styles every element
with a ``style`` attribute) and ``data:`` images (a rasterised part of a figure) only."""

_STYLE = """
body { font-family: system-ui, -apple-system, "Segoe UI", Roboto, "DejaVu Sans", sans-serif; margin: 0 auto;
       max-width: 72rem; padding: 1rem 1.5rem 3rem; color: #1a1a1a; line-height: 1.45; }
h1 { font-size: 1.6rem; margin-bottom: 0.2rem; overflow-wrap: anywhere; }
h2 { font-size: 1.2rem; border-bottom: 1px solid #ccc; padding-bottom: 0.2rem; margin-top: 2rem; }
.origin, .note { color: #555; font-size: 0.9rem; overflow-wrap: anywhere; }
.description { white-space: pre-wrap; overflow-wrap: anywhere; }
figure { margin: 1rem 0; }
figure svg { max-width: 100%; height: auto; display: block; }
figcaption { font-size: 0.85rem; color: #444; margin-top: 0.3rem; }
table { border-collapse: collapse; font-size: 0.85rem; margin: 0.5rem 0; }
th, td { border: 1px solid #ddd; padding: 0.15rem 0.5rem; text-align: right; }
th { background: #f3f3f3; }
td.text, th.text { text-align: left; overflow-wrap: break-word; max-width: 22rem; }
td { white-space: nowrap; }
td.text { white-space: normal; }
tbody tr:hover { background: #fff6d5; }
dl.facts { display: grid; grid-template-columns: max-content 1fr; gap: 0.1rem 1rem; font-size: 0.9rem; }
dl.facts dt { color: #555; }
dl.facts dd { margin: 0; overflow-wrap: anywhere; }
.warning { color: #8a4b00; }
.scroll { overflow-x: auto; }
g.lv-vessel path { cursor: help; }
g.lv-vessel:hover path { stroke-opacity: 0.35 !important; }
"""


@dataclass
class HtmlReport:
    """A rendered report and what it was made of (SI inside; the page converts)."""

    html: str
    network: object
    solution: object
    periodic: object
    indices: object
    study: object | None
    inflow_label: str
    vessels: list = field(default_factory=list)
    """One dict per vessel: the values its tooltip and the vessel table show (display units)."""


# --- escaping ---------------------------------------------------------------------------------------------------

def _text(value) -> str:
    """Text for HTML content or an attribute: ``<>&"'`` escaped."""
    return html.escape(str(value), quote=True)


def json_for_script(data) -> str:
    """JSON that can stand inside ``<script type="application/json">``: ``<``, ``>`` and ``&`` as ``\\u003c``,
    ``\\u003e``, ``\\u0026`` (so ``</script>`` or ``<!--`` in a name cannot end or change the block), and
    non-finite numbers as ``null`` (JSON has no NaN).

    >>> json_for_script({"name": "</script><b>&"})
    '{"name": "\\\\u003c/script\\\\u003e\\\\u003cb\\\\u003e\\\\u0026"}'
    """
    text = json.dumps(_finite(data), ensure_ascii=False, allow_nan=False)
    return text.replace("<", "\\u003c").replace(">", "\\u003e").replace("&", "\\u0026")


def _finite(value):
    if isinstance(value, dict):
        return {str(k): _finite(v) for k, v in value.items()}
    if isinstance(value, list | tuple):
        return [_finite(v) for v in value]
    if isinstance(value, np.generic):
        value = value.item()
    if isinstance(value, float) and not math.isfinite(value):
        return None
    return value


def _unit(unit: str) -> str:
    """A unit as lineanalog spells it (``mmHg*s/ml``, ``dyn*s/cm^5``) as text: ``mmHg·s/ml``, ``dyn·s/cm⁵``."""
    powers = str.maketrans("0123456789-", "⁰¹²³⁴⁵⁶⁷⁸⁹⁻")
    return re.sub(r"\^(-?\d+)", lambda m: m.group(1).translate(powers), unit.replace("*", "·"))


def _number(value, digits: int = 4) -> str:
    if value is None or (isinstance(value, float) and not math.isfinite(value)):
        return "—"
    return f"{value:.{digits}g}"


# --- figures as inline SVG --------------------------------------------------------------------------------------

def svg_of(figure, prefix: str, titles: dict | None = None) -> str:
    """``figure`` as an inline ``<svg>`` element: no XML prologue, every ``id`` (and every reference to one)
    prefixed by ``prefix`` so that several figures in one page never share an id, and a ``<title>`` (escaped)
    first inside each group whose matplotlib ``gid`` is a key of ``titles`` (the browser shows it on hover)."""
    from matplotlib import rc_context

    buffer = io.StringIO()
    with rc_context({"svg.hashsalt": prefix}):  # ids from the content, not a random salt: the same page each run
        figure.savefig(buffer, format="svg", metadata={"Date": None})
    text = buffer.getvalue()
    text = text[text.index("<svg"):]
    text = re.sub(r'\bid="([^"]+)"', lambda m: f'id="{prefix}-{m.group(1)}"', text)
    text = re.sub(r'href="#([^"]+)"', lambda m: f'href="#{prefix}-{m.group(1)}"', text)
    text = re.sub(r"url\(#([^)]+)\)", lambda m: f"url(#{prefix}-{m.group(1)})", text)
    for gid, tip in (titles or {}).items():
        text = text.replace(f'<g id="{prefix}-{gid}">',
                            f'<g id="{prefix}-{gid}" class="lv-vessel"><title>{_text(tip)}</title>', 1)
    return text


PLOT_INCHES = 4.0
"""The narrowest plot area (axes) a figure of the page keeps beside its texts (:func:`wide_enough`)."""


def wide_enough(draw):
    """The figure ``draw(None)`` makes at its own size, or, when its texts need more width than that figure has,
    ``draw(fig)`` on a new constrained-layout figure of the same height as wide as they need.

    Netlist names have any length, and a figure names vessels and sites in its legends and beside its rows: a name
    wider than the figure leaves constrained layout no room for the axes (it then places nothing).  The width
    needed is measured on the first figure before any layout, in inches: :data:`PLOT_INCHES` for the plot area,
    plus, for every axes, how far its tight box (tick labels, axis labels, its legends, the names drawn beside
    its rows that run past it) reaches beyond it, plus the width of each figure legend.  Summed over every axes,
    not per row, it overstates the need of stacked axes (their tick labels counted once each), which only widens
    a figure sooner.  A wider figure is scaled to the page's width by the browser (``max-width: 100%``)."""
    from matplotlib.backends.backend_agg import FigureCanvasAgg
    from matplotlib.figure import Figure

    figure = draw(None)
    width, height = figure.get_size_inches()
    renderer = FigureCanvasAgg(figure).get_renderer()
    dpi = figure.dpi
    beyond = sum(ax.get_tightbbox(renderer).width - ax.bbox.width for ax in figure.axes)
    legends = sum(legend.get_window_extent(renderer).width for legend in figure.legends)
    needed = PLOT_INCHES + (beyond + legends) / dpi
    if needed <= width:
        return figure
    return draw(Figure(figsize=(math.ceil(needed), height), layout="constrained"))


def _figure(svg: str, caption: str, name: str) -> str:
    return (f'<figure id="figure-{name}" class="lv-figure">\n{svg}\n<figcaption>{caption}</figcaption>\n'
            "</figure>")


# --- the report -------------------------------------------------------------------------------------------------

def build_report(network, *, solver: str = "auto", harmonics: int = 25, reflections: bool = True,
                 progress=None) -> HtmlReport:
    """Solve, analyse and render ``network`` (see the module notes).

    Parameters
    ----------
    network : Network
    solver : str
        Passed to :func:`lineanalog.solve`.
    harmonics : int
        Harmonics of the inflow kept in the periodic steady state.
    reflections : bool
        Run the reflection study (one matched-daughters solve per junction and terminal).
    progress : callable, optional
        Called with the name of each stage as it starts (a command's progress bar).
    """
    from lineanalog.analysis.reflection import reflection_study
    from lineanalog.errors import LineanalogError
    from lineanalog.frequency.solver import solve
    from lineanalog.io.waveforms import bundled_inflow_path, read_inflow
    from lineanalog.reports.indices import indices_report
    from lineanalog.time.periodic import periodic_steady_state
    from lineanalog.time.transient import Periodic

    step = progress or (lambda name: None)
    step("solve")
    solution = solve(network, solver=solver, estimate_error=True)
    step("periodic steady state")
    if network.source.inflow is not None:
        t_in, q_in = network.source.inflow_waveform()
        inflow_label = f"{network.source.inflow_origin} (named by the netlist)"
    else:
        t_in, q_in = read_inflow(bundled_inflow_path())
        inflow_label = ("the bundled generic aortic inflow (lineanalog/data/aortic_inflow.csv; none named by the "
                        "netlist)")
    waveform = Periodic.from_samples(t_in - t_in[0], q_in, harmonics=harmonics)
    try:
        periodic = periodic_steady_state(network, waveform, solver=solver)
    except LineanalogError as error:
        raise type(error)(f"the pulse over one beat for {inflow_label}: {error}") from None
    step("indices")
    indices = indices_report(periodic, pressure_unit="mmHg", system=network.unit_system)
    study = None
    if reflections:
        step("reflections")
        study = reflection_study(network)
    step("figures")
    report = HtmlReport("", network, solution, periodic, indices, study, inflow_label)
    report.vessels = _vessel_values(report)
    report.html = render_html(report)
    return report


def write_report(report: HtmlReport, path) -> None:
    """Write the page atomically (whole or not at all)."""
    from lineanalog.io.files import atomic_write_text

    atomic_write_text(path, report.html)


def _vessel_values(report: HtmlReport) -> list:
    """Per vessel, in display units (cm, ml/s, mmHg, m/s, mmHg·s/ml): length, mean radius, mean wave speed, Z0 at
    its middle, the pressure and flow over the beat at its middle, and (with the reflection study) the range of
    |Γ| from theory over the band at the junction, joint or terminal it carries the wave to."""
    network, periodic, study = report.network, report.periodic, report.study
    # the site each vessel carries the wave to (its far end): its |Γ| from theory over the band
    reflection = {} if study is None else {site.incident: site for site in study.sites}
    rows = []
    for vessel in network.vessels:
        s = np.linspace(0.0, vessel.length, 33)
        middle = np.array([0.5 * vessel.length])
        p = periodic.pressure(vessel.name, middle).ravel()
        q = periodic.flow(vessel.name, middle).ravel()
        rows.append({
            "name": vessel.name, "proximal": vessel.proximal, "distal": vessel.distal,
            "length_cm": units.from_si(vessel.length, "length", "cm"),
            "radius_cm": units.from_si(float(np.mean(np.sqrt(vessel.area(s) / np.pi))), "length", "cm"),
            "wave_speed_m_per_s": float(np.mean(vessel.wave_speed(s))),
            "z0_mmHg_s_per_ml": units.from_si(float(np.real(vessel.characteristic_impedance(middle)[0])),
                                              "resistance", "mmHg*s/ml"),
            "systolic_mmHg": units.from_si(float(np.max(p)), "pressure", "mmHg"),
            "diastolic_mmHg": units.from_si(float(np.min(p)), "pressure", "mmHg"),
            "pulse_mmHg": units.from_si(float(np.ptp(p)), "pressure", "mmHg"),
            "mean_flow_ml_per_s": units.from_si(float(np.mean(q)), "flow", "ml/s"),
        })
        site = reflection.get(vessel.name)
        if site is not None:
            gamma = np.abs(study.theory[site.node])
            rows[-1].update({"reflects_at": site.node, "reflects_at_role": site.role,
                             "gamma_theory_min": float(np.min(gamma)), "gamma_theory_max": float(np.max(gamma))})
    return rows


def _tooltip(row: dict) -> str:
    return (f"{row['name']} ({row['proximal']} → {row['distal']})\n"
            f"length {_number(row['length_cm'])} cm, mean radius {_number(row['radius_cm'], 3)} cm\n"
            f"mean wave speed {_number(row['wave_speed_m_per_s'], 3)} m/s, "
            f"Z0 {_number(row['z0_mmHg_s_per_ml'], 3)} mmHg·s/ml (mid-vessel, lossless)\n"
            f"pressure at mid-vessel {_number(row['systolic_mmHg'], 4)}/{_number(row['diastolic_mmHg'], 4)} mmHg "
            f"(pulse {_number(row['pulse_mmHg'], 3)} mmHg), mean flow {_number(row['mean_flow_ml_per_s'], 3)} ml/s"
            + (f"\n|Γ| at its end '{row['reflects_at']}' ({row['reflects_at_role']}, theory): "
               f"{value_span([row['gamma_theory_min'], row['gamma_theory_max']])}" if "reflects_at" in row else ""))


def _tree_svg(report: HtmlReport) -> str:
    from lineanalog.plotting.tree import network_figure, tree_layout

    network = report.network
    values = {row["name"]: row["pulse_mmHg"] for row in report.vessels}
    figure = wide_enough(lambda fig: network_figure(network, values=values, value_label="pulse pressure (mmHg)",
                                                    ax=None if fig is None else fig.add_subplot()))
    ax = figure.axes[0]
    layout = tree_layout(network)
    rows = {name: i for i, name in enumerate(layout.order)}
    index = {vessel.name: i for i, vessel in enumerate(network.vessels)}
    titles = {}
    by_name = {row["name"]: row for row in report.vessels}
    for name in layout.order:
        # an invisible wide line over each vessel's row: the hover target carrying the vessel's <title>
        (line,) = ax.plot([layout.start[name], layout.end[name]], [-rows[name], -rows[name]], color="#ff8c00",
                          lw=7.0, alpha=0.0, solid_capstyle="butt", zorder=5)
        gid = f"lv-vessel-{index[name]}"
        line.set_gid(gid)
        titles[gid] = _tooltip(by_name[name])
    return svg_of(figure, "tree", titles)


def _waveform_sites(network):
    """(labels, sites, groups): the root and the netlist's named sites (by their labels); else the root and every
    terminal, named by their vessels and grouped by the branch their path leaves the trunk by (as ``pulse``)."""
    from lineanalog.plotting import branch_groups, terminal_vessel
    from lineanalog.time.transient import terminal_sites

    sites = terminal_sites(network)  # the source's site first
    if network.sites:
        return ["root"] + list(network.sites), [sites[0]] + [tuple(v) for v in network.sites.values()], None
    terminals = list(network.terminal_nodes)
    regions = branch_groups(network, terminals)
    labels = [f"{terminal_vessel(network, network.source.node)} (root)"] + [terminal_vessel(network, n)
                                                                          for n in terminals]
    return labels, sites, ["root"] + [regions[n] for n in terminals]


def render_html(report: HtmlReport) -> str:
    """The page (see the module notes)."""
    from lineanalog import __version__
    from lineanalog.plotting.reflection import reflection_figure
    from lineanalog.plotting.run import input_impedance_figure
    from lineanalog.plotting.timedomain import terminal_waveforms_figure

    network, solution, periodic = report.network, report.solution, report.periodic
    system = network.unit_system
    title = network.title or network.origin
    parts = []
    parts.append(f"<h1>{_text(title)}</h1>")
    parts.append(f'<p class="origin">Report by lineanalog {_text(__version__)} on the netlist '
                 f"<code>{_text(network.origin)}</code></p>")
    if network.description:
        parts.append(f'<p class="description">{_text(network.description)}</p>')
    parts.append(_facts(report))

    parts.append('<h2 id="tree">The network</h2>')
    parts.append(_figure(_tree_svg(report), "Every vessel on a row of its own, from the source outwards (lengths to "
                         "scale, line width following the radius, terminations as symbols), coloured by the pulse "
                         "pressure at its middle (colour bar). Hover a vessel for its values; the table at the end "
                         "lists them.", "tree"))

    parts.append('<h2 id="impedance">Input impedance</h2>')
    parts.append(_figure(svg_of(input_impedance_figure(solution, system=system), "zin"),
                         f"Modulus and unwrapped phase of Z_in at the source node "
                         f"<code>{_text(network.source.node)}</code>, at the netlist's {solution.f.size} "
                         f"frequencies ({solution.solver} solver).", "impedance"))

    labels, sites, groups = _waveform_sites(network)
    p = np.column_stack([periodic.pressure(v, s) for v, s in sites])
    q = np.column_stack([periodic.flow(v, s) for v, s in sites])
    figure = wide_enough(lambda fig: terminal_waveforms_figure(
        periodic.t, labels, p, q, pressure_unit="mmHg", flow_unit="ml/s", groups=groups,  # (it escapes the $)
        title=f"Pressure and flow over one beat — {title}", fig=fig))
    which = "the netlist's named sites" if network.sites else "the root and every terminal (the netlist names no sites)"
    parts.append('<h2 id="waveforms">Waveforms</h2>')
    parts.append(_figure(svg_of(figure, "waves"), f"Periodic steady state at {_text(which)}: "
                         f"{periodic.waveform.harmonics.size - 1} harmonics of the inflow, "
                         f"{_text(report.inflow_label)}.", "waveforms"))

    parts.append('<h2 id="indices">Haemodynamic indices</h2>')
    parts.append(_indices_html(report.indices, system))

    if report.study is not None:
        parts.append('<h2 id="reflections">Reflections</h2>')
        parts.append(_figure(svg_of(wide_enough(lambda fig: reflection_figure(report.study, fig=fig)), "gamma"),
                             "Reflection coefficients from theory (eq. 6 generalised, from the local characteristic "
                             "admittances), measured with matched daughters and measured in the network.",
                             "reflections"))
        parts.append(_reflection_html(report.study))

    parts.append('<h2 id="vessels">Vessels</h2>')
    parts.append(_vessels_html(report.vessels))
    z = solution.input_impedance() * units.from_si(1.0, "resistance", "mmHg*s/ml")
    data = {"title": network.title, "origin": str(network.origin), "description": network.description,
            "solver": solution.solver, "frequencies_Hz": solution.f.tolist(),
            "input_impedance_mmHg_s_per_ml": {"real": z.real.tolist(), "imag": z.imag.tolist()},
            "vessels": report.vessels}
    body = "\n".join(parts)
    return ("<!DOCTYPE html>\n<html lang=\"en\">\n<head>\n<meta charset=\"utf-8\">\n"
            f'<meta http-equiv="Content-Security-Policy" content="{CONTENT_SECURITY_POLICY}">\n'
            '<meta name="viewport" content="width=device-width, initial-scale=1">\n'
            f"<title>{_text(title)} — lineanalog report</title>\n<style>{_STYLE}</style>\n</head>\n<body>\n"
            f"{body}\n"
            f'<script type="application/json" id="lineanalog-data">{json_for_script(data)}</script>\n'
            "</body>\n</html>\n")


def _facts(report: HtmlReport) -> str:
    network, solution = report.network, report.solution
    kcl, law = solution.residual()
    facts = [
        ("network", f"{len(network.vessels)} vessels, {len(network.nodes)} nodes, {len(network.terminations)} "
                    f"terminations; {network.source.kind} source at '{network.source.node}'"),
        ("solve", f"{solution.f.size} frequencies ({solution.f.min():g}–{solution.f.max():g} Hz), "
                  f"{solution.circuit.n_cells} cells, {solution.solver} solver; residuals: current law {kcl:.1e}, "
                  f"branch law {law:.1e}"),
        ("discretisation error", _error_text(network, solution)),
        ("inflow", f"{report.inflow_label}; period {report.periodic.period:.4g} s, mean flow "
                   f"{units.from_si(report.periodic.waveform.mean, 'flow', 'ml/s'):.4g} ml/s"),
    ]
    items = "\n".join(f"<dt>{_text(k)}</dt><dd>{_text(v)}</dd>" for k, v in facts)
    return f'<dl class="facts">\n{items}\n</dl>'


def _error_text(network, solution) -> str:
    estimate = solution.error_estimate
    if estimate is None:
        return "not estimated"
    rule = network.discretisation
    tolerance = rule.tolerance if rule.rule == "tolerance" else None
    zin, p, f_worst = estimate.worst_away_from_resonances(tolerance) if tolerance else estimate.worst()
    text = (f"Richardson estimate from a second solve at three times the cells (rule: {rule.rule}"
            + (f" {rule.tolerance:g}" if tolerance else "") + f"): Z_in {zin:.1e}, pressure {p:.1e} "
            f"(relative; worst at {f_worst:g} Hz)")
    if tolerance:
        resonant = estimate.at_resonance(tolerance)
        if resonant.any():
            text += (f"; at the {int(resonant.sum())} resonance frequencies of Z_in, where a relative error has no "
                     f"bound, {np.nanmax(estimate.input_impedance_natural[resonant]):.1e} on the scale of Z0")
    return text


def _table(header, rows, text_columns=()) -> str:
    head = "".join(f'<th class="text">{_text(h)}</th>' if i in text_columns else f"<th>{_text(h)}</th>"
                   for i, h in enumerate(header))
    body = "\n".join("<tr>" + "".join(f'<td class="text">{_text(c)}</td>' if i in text_columns else
                                      f"<td>{_text(c)}</td>" for i, c in enumerate(row)) + "</tr>" for row in rows)
    return f'<div class="scroll"><table>\n<thead><tr>{head}</tr></thead>\n<tbody>\n{body}\n</tbody>\n</table></div>'


def _indices_html(report, system) -> str:
    from lineanalog.reports.indices import report_units

    indices = report.indices
    table = report_units("mmHg", system)

    def q(value, dimension, digits=4):
        return _number(units.from_si(value, dimension, table[dimension]), digits)

    header = ["site", "vessel", f"from root ({_unit(table['length'])})", "systolic (mmHg)", "diastolic (mmHg)",
              "mean (mmHg)", "pulse (mmHg)", "amplification", "foot (s)"]
    rows = [[label, site.vessel, q(site.distance, "length"), q(site.pressure.systolic, "pressure"),
             q(site.pressure.diastolic, "pressure"), q(site.pressure.mean, "pressure"),
             q(site.pressure.pulse, "pressure"), f"{site.amplification:.3f}", f"{site.foot.time:.4f}"]
            for label, site in indices.sites.items()]
    parts = [_table(header, rows, text_columns=(0, 1))]
    if indices.pwv:
        rows = [[name, f"{pwv.proximal} → {pwv.distal}", f"{pwv.velocity:.3f}", q(pwv.path_length, "length"),
                 f"{1000 * pwv.delay:.1f}"] for name, pwv in indices.pwv.items()]
        parts.append(_table(["pulse wave velocity", "sites", "m/s", f"path ({_unit(table['length'])})",
                             "foot to foot (ms)"], rows, text_columns=(0, 1)))
    ru, cu = _unit(table["resistance"]), _unit(table["compliance"])
    c, m = indices.compliance, indices.first_minimum
    rows = [["total peripheral resistance", q(indices.total_peripheral_resistance, "resistance"), ru],
            ["mean inflow", q(indices.mean_inflow, "flow"), _unit(table["flow"])],
            ["stroke volume", q(indices.stroke_volume, "volume"), _unit(table["volume"])],
            ["compliance, total", q(c.total, "compliance"), cu],
            ["compliance of the vessels", q(c.vessels, "compliance"), cu],
            ["compliance of the terminals", q(c.terminals, "compliance"), cu],
            [f"characteristic impedance (mean |Z_in|, {indices.zc_band[0]:g}–{indices.zc_band[1]:g} Hz)",
             q(indices.zc_frequency, "resistance"), ru],
            [f"characteristic impedance (early systolic P–Q slope, to {100 * indices.zc_fraction:g} % of the rise)",
             q(indices.zc_time, "resistance"), ru],
            ["first minimum of |Z_in|", "—" if m is None else f"{m.frequency:.3f}", "Hz"]]
    parts.append(_table(["quantity", "value", "unit"], rows, text_columns=(0, 2)))
    for warning in report.warnings:
        parts.append(f'<p class="warning">warning: {_text(warning)}</p>')
    return "\n".join(parts)


def value_span(values) -> str:
    """``low–high`` to 3 decimals, or one value where they differ by at most 5e-4 (as shown); the report's
    reflection table and ``lineanalog reflect``'s summary print |Γ| over a band with it."""
    low, high = float(np.min(values)), float(np.max(values))
    return f"{high:.3f}" if abs(high - low) <= 5e-4 else f"{low:.3f}–{high:.3f}"


def _reflection_html(study) -> str:
    header = ["node", "role", "from vessel", "into", "|Γ| theory", "|Γ| in the network", "matched − theory",
              "verdict"]
    rows = []
    for site in study.sites:
        verdict = "well matched" if study.well_matched(site.node) else "reflects"
        if study.kind(site.node) != "none":
            verdict += f", {study.kind(site.node)}"
        departure = float(np.max(np.abs(study.matched[site.node] - study.theory[site.node])))
        rows.append([site.node, site.role, site.incident, ", ".join(site.others),
                     value_span(np.abs(study.theory[site.node])), value_span(np.abs(study.network_measured[site.node])),
                     f"{departure:.1e}", verdict])
    note = (f'<p class="note">{study.f.size} frequencies ({study.f.min():g}–{study.f.max():g} Hz); well matched: '
            f"|Γ| at most {study.threshold:g} at every frequency; the measurement with matched daughters agrees with "
            f"the theory to {study.agreement():.1e} (the discretisation error).</p>")
    return _table(header, rows, text_columns=(0, 1, 2, 3, 7)) + "\n" + note + "".join(
        f'\n<p class="note">note: {_text(n)}</p>' for n in study.notes)


def _vessels_html(vessels) -> str:
    header = ["vessel", "from → to", "length (cm)", "mean radius (cm)", "mean wave speed (m/s)",
              "Z0 (mmHg·s/ml)", "systolic (mmHg)", "diastolic (mmHg)", "pulse (mmHg)", "mean flow (ml/s)",
              "|Γ| at its end (theory)"]
    rows = [[r["name"], f"{r['proximal']}\u00a0→\u00a0{r['distal']}", _number(r["length_cm"]),
             _number(r["radius_cm"], 3),
             _number(r["wave_speed_m_per_s"], 3), _number(r["z0_mmHg_s_per_ml"], 3), _number(r["systolic_mmHg"]),
             _number(r["diastolic_mmHg"]), _number(r["pulse_mmHg"], 3), _number(r["mean_flow_ml_per_s"], 3),
             value_span([r["gamma_theory_min"], r["gamma_theory_max"]]) if "reflects_at" in r else "—"]
            for r in vessels]
    return ('<p class="note">At each vessel\'s middle over the beat of the periodic steady state; Z0 = ρc/A of the '
            "lossless line; |Γ| over the band at the junction, joint or terminal the vessel carries the wave from the "
            "source to (— where another vessel reaches that node first: a vessel closing a loop).</p>\n"
            + _table(header, rows, text_columns=(0, 1)))
