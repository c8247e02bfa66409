"""``lineanalog draw NETLIST -o tree.svg``: a schematic of the network (:mod:`lineanalog.plotting.tree`)."""

from __future__ import annotations

from pathlib import Path

import numpy as np

from lineanalog.commands import add_netlist_argument, load_network

FORMATS = ("svg", "pdf", "png")
COLOURS = ("none", "radius", "wave_speed", "pulse_pressure")


def register(subparsers) -> None:
    parser = subparsers.add_parser(
        "draw", help="draw the network: every vessel on a row, from the source outwards",
        description="Draw a schematic of the network: vessels from the source outwards along the shortest paths "
                    "(loops closed by dashed lines), one row per vessel with its name, line width following the "
                    "radius, terminations as symbols; optionally coloured by the mean radius, the mean wave "
                    "speed or the pulse pressure at each vessel's middle (periodic steady state with the "
                    "netlist's inflow, else the bundled generic one). The format follows the file name's suffix "
                    "(.svg, .pdf or .png).")
    add_netlist_argument(parser)
    parser.add_argument("-o", "--output", default="tree.svg", help="output file (default: tree.svg)")
    parser.add_argument("--colour", "--color", dest="colour", choices=COLOURS, default="none",
                        help="colour the vessels by a value (default: none)")
    parser.add_argument("--schematic", action="store_true",
                        help="one unit per vessel along the x axis, not vessel lengths to scale")
    parser.set_defaults(handler=run)


def run(args) -> int:
    from lineanalog.errors import LineanalogError
    from lineanalog.io.files import atomic_path, check_output_directory
    from lineanalog.plotting.tree import network_figure

    output = Path(args.output)
    suffix = output.suffix.lower().lstrip(".")
    if suffix not in FORMATS:
        raise LineanalogError(f"{output}: the drawing's format follows the file name's suffix; expected one of "
                              f"{', '.join('.' + f for f in FORMATS)}")
    check_output_directory(output.parent, [output.name])  # (a bare name's parent is ".")
    network = load_network(args.netlist)
    values, label = _values(network, args.colour)
    figure = network_figure(network, values=values, value_label=label, to_scale=not args.schematic)
    with atomic_path(output) as temporary:
        figure.savefig(temporary, format=suffix, dpi=150)
    print(f"{network.origin}: drew {len(network.vessels)} vessels to {output}"
          + (f", coloured by {label}" if values else ""))
    return 0


def _values(network, colour: str):
    """Vessel → value (in the netlist's units) and the colour bar's label."""
    from lineanalog.model import units

    system = network.unit_system
    if colour == "none":
        return None, ""
    if colour in ("radius", "wave_speed"):
        dimension = "length" if colour == "radius" else "wave_speed"
        unit = units.unit_label(dimension, system)
        values = {}
        for vessel in network.vessels:
            s = np.linspace(0.0, vessel.length, 33)
            si = np.sqrt(vessel.area(s) / np.pi) if colour == "radius" else vessel.wave_speed(s)
            values[vessel.name] = units.from_si(float(np.mean(si)), dimension, unit)
        return values, f"mean {colour.replace('_', ' ')} ({unit})"
    from lineanalog.io.waveforms import bundled_inflow_path, read_inflow
    from lineanalog.time.periodic import periodic_steady_state

    inflow = network.source.inflow_waveform() if network.source.inflow is not None else \
        read_inflow(bundled_inflow_path())
    steady = periodic_steady_state(network, inflow)
    values = {}
    for vessel in network.vessels:
        p = steady.pressure(vessel.name, np.array([0.5 * vessel.length]))
        values[vessel.name] = units.from_si(float(np.ptp(p)), "pressure", "mmHg")
    return values, "pulse pressure at mid-vessel (mmHg)"
