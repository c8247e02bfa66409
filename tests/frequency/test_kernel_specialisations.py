"""Each tree kernel is compiled for one signature, whatever kind of solve calls it (issue 24, the first run on a
fresh install).

numba compiles a kernel once per distinct list of argument types: a literal ``0`` where another caller passes an
int64, or a 2-D array where another passes a 1-D one, compiles the whole kernel again, and with it every kernel it
calls (a run function costs about 3.7 s of CPU time a compile).  The solves of every kind (input impedance only,
chosen sites, every node, and every node of one block split over two threads) must together leave at most one
signature per kernel.  Run in a fresh process with an empty numba cache (``NUMBA_CACHE_DIR``; about half a minute of
CPU time): a kernel loaded from the cache brings the code of the kernels it calls inside it, and those are then
never typed in the process, so a warm process cannot tell; and in the test session other tests compile kernels of
their own around these helpers.  The batch path is not covered here."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from lineanalog.frequency.solver import compiled_available

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = """
import numba
import numpy as np
import lineanalog
import lineanalog.frequency.kernels as kernels
from lineanalog.frequency.kernels import (back_substitution, blocks, chain_runs, forward_sweep, residual,
                                          samples)

network = lineanalog.examples.load("bifurcation")
f = np.linspace(0.0, 20.0, 40)
lineanalog.solve(network, f, outputs="input", backend="compiled")
lineanalog.solve(network, f, outputs=["left-end", ("right", 0.01)], backend="compiled")
lineanalog.solve(network, f, backend="compiled")
# one block of frequencies over more positions than SPLIT_POSITIONS: the back substitution on two threads
long = lineanalog.parse_netlist('''
[netlist]
units = "SI"
[blood]
density = 1050
[analysis]
frequencies = [0.0, 1.0, 5.0, 10.0]
[discretisation]
shape = "T"
cells = %d
[[vessel]]
name = "tube"
proximal = "in"
distal = "out"
length = 1.0
area = 1e-4
wave_speed = 5.0
[[termination]]
node = "out"
kind = "matched"
[source]
node = "in"
kind = "flow"
amplitude = 1e-6
''' % (kernels.SPLIT_POSITIONS + 1), source="<long tube>")
lineanalog.solve(long, backend="compiled")
for module in (back_substitution, blocks, chain_runs, forward_sweep, residual, samples):
    for name, value in vars(module).items():
        if isinstance(value, numba.core.dispatcher.Dispatcher) and len(value.signatures) > 1:
            print(module.__name__, name, value.signatures)
print("checked")
"""


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
def test_every_kind_of_solve_compiles_each_kernel_once(tmp_path):
    environment = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    done = subprocess.run([sys.executable, "-c", SCRIPT], cwd=ROOT, env=environment, capture_output=True, text=True,
                          timeout=1800)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.strip().splitlines()
    assert lines[-1] == "checked" and len(lines) == 1, done.stdout
