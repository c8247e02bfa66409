"""``lineanalog check NETLIST``: validate a netlist and describe the network."""

from __future__ import annotations

import numpy as np

from lineanalog.commands import add_memory_argument, add_netlist_argument, load_network


def register(subparsers) -> None:
    parser = subparsers.add_parser("check", help="validate a netlist and print what it describes",
                                   description="Validate a netlist; print its vessels, nodes, junctions, terminals, "
                                               "cells, the memory a run needs, total compliance and steady "
                                               "resistance.  Exit 1 on errors, and when a run would not fit in "
                                               "memory.")
    add_netlist_argument(parser)
    add_memory_argument(parser)
    parser.set_defaults(handler=run)


def run(args) -> int:
    from lineanalog.circuit.cells import build_circuit, cell_counts
    from lineanalog.errors import SolveError
    from lineanalog.frequency.budget import check_budget, estimate
    from lineanalog.frequency.solver import solve
    from lineanalog.model import units

    network = load_network(args.netlist)
    f_max = float(np.max(network.frequencies))
    counts = cell_counts(network, f_max)
    job = estimate(network, network.frequencies.size, f_max, estimate_error=True, cells=counts)
    check_budget(job, args.max_memory)  # what `run` will need, before this command builds anything
    circuit = build_circuit(network, f_max, counts=counts)
    summary = network.summary()
    print(f"{network.origin}: {network.title or '(untitled)'}")
    print(f"  vessels      {summary['vessels']}   ({summary['total_length_m'] * 100:.4g} cm in all)")
    print(f"  nodes        {summary['nodes']}   junctions: {_names(summary['junctions'])}")
    print(f"  terminals    {len(summary['terminals'])}: "
          + ", ".join(f"{n} ({network.terminations[n].kind})" for n in summary["terminals"]))
    print(f"  source       {network.source.kind} at '{network.source.node}'"
          + (f"; inflow over one beat: {network.source.inflow_origin} ({len(network.source.inflow[0])} rows, "
             f"period {network.source.inflow[0][-1] - network.source.inflow[0][0]:.4g} s)"
             if network.source.inflow is not None else ""))
    print(f"  loops        {summary['loops']}")
    shapes = sorted({layout.shape for layout in circuit.layouts})
    print(f"  cells        {circuit.n_cells} ({', '.join(shapes)}), {circuit.n_nodes} circuit nodes, "
          f"resolving {f_max:g} Hz")
    print(f"  frequencies  {network.frequencies.size}, {network.frequencies.min():g}–{f_max:g} Hz")
    refinements = "; a refinement the estimate asks for is counted when it is made" if job.error_estimate else ""
    print(f"  memory       `run` needs {job.describe().split(': ', 1)[1]}{refinements}")
    compliance = summary["total_compliance_m3_per_Pa"]
    print(f"  compliance   {units.format_quantity(compliance, 'compliance', 'ml/mmHg', 4)} "
          f"({units.format_quantity(compliance, 'compliance', 'cm^5/dyn', 4)})")
    vessel_resistance = sum(v.steady_resistance() for v in network.vessels)
    print(f"  resistance   vessels (Poiseuille, summed) "
          f"{units.format_quantity(vessel_resistance, 'resistance', 'dyn*s/cm^5', 4)}", end="")
    try:
        steady = solve(network, f=[0.0], circuit=circuit).input_impedance()[0]
        print(f"; steady input resistance {units.format_quantity(float(steady.real), 'resistance', 'dyn*s/cm^5', 4)}"
              f" ({units.format_quantity(float(steady.real), 'resistance', 'mmHg*s/ml', 4)})")
    except SolveError as error:
        print(f"; steady input resistance: none ({error})")
    print("ok")
    return 0


def _names(items) -> str:
    return ", ".join(items) if items else "none"
