"""Print the tables of docs/trees.md from the bundled literature netlists.

    python netlists/literature/summary.py

For every tree: its size and steady input resistance; for ADAN56 and the 55-artery tree: the input impedance
(modulus and phase) over 0-20 Hz and the pressure along the aorta to the femoral artery relative to the root
pressure, at the first harmonics of a 1 Hz heart rate.  Results are per unit inflow (the netlists' 1 ml/s source).
"""

from __future__ import annotations

import sys
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent.parent.parent))

import lineanalog  # noqa: E402
from lineanalog import examples
from lineanalog.model import units  # noqa: E402

TREES = ["boileau2015-common-carotid", "boileau2015-upper-thoracic-aorta", "boileau2015-aortic-bifurcation", "adan56",
         "stergiopulos1992-55", "matthys2007-37", "circle-of-willis", "pwdb-baseline"]
IMPEDANCE_F = [0.0, 1.0, 2.0, 3.0, 4.0, 5.0, 6.0, 8.0, 10.0, 12.0, 15.0, 20.0]
ALONG_F = [1.0, 2.0, 3.0, 5.0]
FEMORAL = {"adan56": "femoral_R_II", "stergiopulos1992-55": "R. Femoral"}
RESISTANCE_UNIT = "mmHg*s/ml"


def overview():
    print("| netlist | vessels | terminals | loops | total length (cm) | compliance (ml/mmHg) | "
          f"steady input resistance ({RESISTANCE_UNIT}) |")
    print("|---|---|---|---|---|---|---|")
    for name in TREES:
        network = examples.load(name)
        z0 = lineanalog.solve(network, f=[0.0, 20.0]).input_impedance()[0].real
        length = sum(v.length for v in network.vessels) * 100
        compliance = units.from_si(network.total_compliance(), "compliance", "ml/mmHg")
        print(f"| `{name}` | {len(network.vessels)} | {len(network.terminations)} | {len(network.loops())} | "
              f"{length:.1f} | {compliance:.3g} | {units.from_si(z0, 'resistance', RESISTANCE_UNIT):.4g} |")


def impedance(names):
    solutions = {n: lineanalog.solve(examples.load(n), f=IMPEDANCE_F) for n in names}
    header = " | ".join(f"`{n}` \\|Z\\| ({RESISTANCE_UNIT}) | phase (deg)" for n in names)
    print(f"| f (Hz) | {header} |")
    print("|---" * (1 + 2 * len(names)) + "|")
    for i, f in enumerate(IMPEDANCE_F):
        cells = []
        for n in names:
            z = solutions[n].input_impedance()[i]
            cells += [f"{units.from_si(abs(z), 'resistance', RESISTANCE_UNIT):.4g}", f"{np.degrees(np.angle(z)):.1f}"]
        print(f"| {f:g} | " + " | ".join(cells) + " |")


def along(name):
    network = examples.load(name)
    vessel = network.vessel(FEMORAL[name])
    solution = lineanalog.solve(network, f=ALONG_F)
    root = solution.node_pressure(network.source.node)
    print("| distance from the root (cm) | node, at the end of | " + " | ".join(f"\\|P/P_root\\| at {f:g} Hz"
                                                                            for f in ALONG_F) + " |")
    print("|---" * (2 + len(ALONG_F)) + "|")
    distance = 0.0
    print("| 0.0 | root | " + " | ".join("1" for _ in ALONG_F) + " |")
    for segment, forward in network.path_segments(vessel.distal):
        distance += segment.length * 100
        node = segment.distal if forward else segment.proximal
        ratio = np.abs(solution.node_pressure(node) / root)
        print(f"| {distance:.1f} | {segment.name} | " + " | ".join(f"{r:.3f}" for r in ratio) + " |")


def main() -> int:
    print("## Overview\n")
    overview()
    print("\n## Input impedance, ADAN56 and the 55-artery tree\n")
    impedance(["adan56", "stergiopulos1992-55"])
    for name in FEMORAL:
        print(f"\n## Pressure along the aorta to the femoral artery, `{name}`\n")
        along(name)
    return 0


if __name__ == "__main__":
    sys.exit(main())
