"""Time to draw the wave diagram (``lineanalog step`` / ``pulse``'s ``wave_diagram.png``) for real and synthetic
paths, against the earlier Gouraud-shaded ``pcolormesh`` of every cell and step.

Run from the repository root:  ``python benchmarks/draw_speed.py``  (``--help`` for the options).  Cases:

- ``step:NAME``: the path the command draws for ``lineanalog step NAME`` (default settings: 40 cells in the
  vessel of shortest transit time, at most 20,000 cells; its latest-reached terminal);
- ``pulse:NAME``: the path of ``lineanalog pulse NAME`` (its farthest terminal, 200 samples per beat);
- ``synthetic:CELLS:STEPS``: a travelling wave on CELLS positions and STEPS times (``4534:7377`` is the size of
  the 18-vessel tree of issue 25, whose Gouraud mesh took about 4 minutes).

Each case is drawn ``--repeats`` times (the median printed; the first draw of the process includes matplotlib's
font set-up and is left out) and saved as PNG at 120 dpi.  ``--old CELLS_LIMIT`` also times the Gouraud mesh
for cases up to that many cells × steps (it needs about 190 bytes per cell and step: 6 GB at 4534 × 7377, more
than this machine can give).  The machine's load average is printed first.
"""

from __future__ import annotations

import argparse
import os
import statistics
import tempfile
import time
from pathlib import Path

import numpy as np


def step_case(name):
    from lineanalog.commands import load_network
    from lineanalog.commands.step import _latest_terminal, resolution_cells, sites_along, source_step, with_overrides
    from lineanalog.time.fronts import RayTheory
    from lineanalog.time.transient import Step, path_sites, simulate, state_equations

    network = with_overrides(load_network(name), None, None, 40, 20000)
    resolution_cells(network, 40, 20000)
    network, value = source_step(network, None, False)
    equations = state_equations(network)
    rays = RayTheory(network)
    arrivals = [rays.approach(v, s)[0] for _, v, s in sites_along(network, 3)]
    terminal = _latest_terminal(network, rays)
    distance, path, sign, z0 = path_sites(equations.circuit, terminal)
    run = simulate(equations, Step(value), 2.0 * max(arrivals), None, sites=path, everywhere=False)
    return distance, run.t, run.site_pressure, run.site_flow * sign, z0


def pulse_case(name):
    from lineanalog.commands import load_network, pulse
    from lineanalog.time.transient import Periodic, path_profile

    network = load_network(name)
    _, t_in, q_in, _ = pulse._inflow(network, argparse.Namespace(
        inflow=None, stroke_volume=None, heart_rate=None, cardiac_output=None, rescale_method="pwdb"))
    waveform = Periodic.from_samples(t_in - t_in[0], q_in, harmonics=pulse.DEFAULT_HARMONICS)
    result = pulse._periodic(network, waveform, argparse.Namespace(method="synthesis", samples=200, shape=None))
    distance, p, q, z0 = path_profile(result, pulse._farthest_terminal(network))
    return distance, result.t, p, q, z0


def synthetic_case(cells, steps):
    x = np.linspace(0.0, 1.5, cells)
    t = np.linspace(0.0, 0.5, steps)
    p = 1000.0 * (1.0 + np.sin(20.0 * x[None, :] - 60.0 * t[:, None]))
    return x, t, p, p * 1e-8, np.full(cells, 0.7e8)


def old_wave_diagram(distance, t, p, q, z0, path):
    """The drawing before issue 25: one Gouraud-shaded mesh of every cell and step per panel."""
    from matplotlib.figure import Figure

    fig = Figure(figsize=(11, 5.2), layout="constrained")
    axes = fig.subplots(1, 2, sharey=True)
    x, y = distance * 100, t * 1e3
    image = axes[0].pcolormesh(x, y, p, shading="gouraud", cmap="viridis")
    fig.colorbar(image, ax=axes[0])
    backward = 0.5 * (p - z0[None, :] * q)
    limit = np.max(np.abs(backward)) or 1.0
    image = axes[1].pcolormesh(x, y, backward, shading="gouraud", cmap="RdBu_r", vmin=-limit, vmax=limit)
    fig.colorbar(image, ax=axes[1])
    fig.savefig(path, dpi=120)


def main(argv=None) -> int:
    parser = argparse.ArgumentParser(prog="python benchmarks/draw_speed.py", description=__doc__.split("\n")[0])
    parser.add_argument("cases", nargs="*", default=["step:trifurcation", "step:adan56",
                                                     "pulse:stergiopulos1992-55", "pulse:adan56",
                                                     "synthetic:4534:7377"])
    parser.add_argument("--repeats", type=int, default=3)
    parser.add_argument("--old", type=float, default=0.0, metavar="CELLS_LIMIT",
                        help="also time the old Gouraud mesh for cases of at most this many cells × steps")
    args = parser.parse_args(argv)
    from lineanalog.plotting.timedomain import wave_diagram_figure

    print(f"load average {os.getloadavg()[0]:.2f} {os.getloadavg()[1]:.2f} {os.getloadavg()[2]:.2f} "
          f"on {os.cpu_count()} CPUs")
    with tempfile.TemporaryDirectory() as scratch:
        out = Path(scratch) / "wave.png"
        wave_diagram_figure(*synthetic_case(50, 60), out)  # the process's first figure: fonts, caches
        print(f"{'case':<30} {'cells':>7} {'steps':>7} {'new (s)':>9} {'old (s)':>9}")
        for case in args.cases:
            kind, _, rest = case.partition(":")
            data = (step_case(rest) if kind == "step" else pulse_case(rest) if kind == "pulse"
                    else synthetic_case(*(int(v) for v in rest.split(":"))))
            times = []
            for _ in range(args.repeats):
                start = time.perf_counter()
                wave_diagram_figure(*data, out, length_unit="cm", pressure_unit="mmHg", title=case)
                times.append(time.perf_counter() - start)
            cells, steps = data[0].size, data[1].size
            old = "-"
            if cells * steps <= args.old:
                start = time.perf_counter()
                old_wave_diagram(*data, out)
                old = f"{time.perf_counter() - start:9.2f}"
            print(f"{case:<30} {cells:>7} {steps:>7} {statistics.median(times):9.2f} {old:>9}", flush=True)
    return 0


if __name__ == "__main__":
    raise SystemExit(main())
