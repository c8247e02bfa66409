"""Each tree kernel is compiled for one signature, whatever kind of solve calls it (issue 24, the first run on a
fresh install).

numba compiles a kernel once per distinct list of argument types: a literal ``0`` where another caller passes an
int64, or a 2-D array where another passes a 1-D one, compiles the whole kernel again, and with it every kernel it
calls (a run function costs about 3.7 s of CPU time a compile).  The solves of every kind (input impedance only,
chosen sites, every node, and every node of one block split over two threads) must together leave at most one
signature per kernel.  The fused Womersley kernels (:mod:`lineanalog.frequency.kernels.womersley`: input only,
every node, chosen sites) hand the sweep and the back substitution their corrections as a tuple (φ, the Womersley
map) where the tabulated path hands a table (the backward error a block's table), so the kernels typed by ``xz`` on
their way (:data:`TUPLE_FORMS`) compile a second time, and only those, and only in that argument (about 13 s of a
cold compile for the input-only kernel; sharing one sweep, branch ``wcompile``, would add its summed form to every
tree's first compile instead: benchmarks/README.md, issue 24).  An affine tree's kernels are handed ``xz`` None
(:attr:`lineanalog.frequency.compiled_tree.TreePlan.affine`: their specialisation without the tabulated steps), a
third form of those and a second of the tabulated every-node group (:data:`AFFINE_AND_TABLE`).
Run in a fresh process with an empty numba cache (``NUMBA_CACHE_DIR``; about a minute of CPU time): a kernel
loaded from the cache brings the code of the kernels it calls inside it, and those are then never typed in the
process, so a warm process cannot tell; and in the test session other tests compile kernels of their own around
these helpers.  The batch path is not covered here."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from lineanalog.frequency.solver import compiled_available

ROOT = Path(__file__).resolve().parents[2]

SCRIPT = """
import inspect
import numba
import numpy as np
import lineanalog
import lineanalog.frequency.kernels as kernels
from lineanalog.frequency import compiled_tree
from lineanalog.frequency.kernels import (back_substitution, blocks, chain_runs, forward_sweep, residual,
                                          samples, womersley)
from lineanalog.physics import bessel_ratio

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
# a Womersley tree: every node of one block (the tabulated path), then every node, chosen sites and input only over
# more than one block of frequencies (the fused kernels, checked to be called)
tree = lineanalog.examples.load("stergiopulos1992-55")
lineanalog.solve(tree, np.linspace(0.0, 20.0, 16), backend="compiled")
calls = []
fused = womersley.womersley_input_solve
womersley.womersley_input_solve = lambda *a, **k: calls.append(1) or fused(*a, **k)
fused_tree = womersley.womersley_tree_solve
womersley.womersley_tree_solve = lambda *a, **k: calls.append(2) or fused_tree(*a, **k)
assert compiled_tree.FUSED_WOMERSLEY
lineanalog.solve(tree, np.linspace(0.0, 20.0, 40), backend="compiled")
lineanalog.solve(tree, np.linspace(0.0, 20.0, 40), outputs=[next(iter(tree.terminations))], backend="compiled")
lineanalog.solve(tree, np.linspace(0.0, 20.0, 40), outputs="input", backend="compiled")
if calls != [2, 2, 1]:
    print("the fused Womersley kernels were not called", calls)
kernels_seen = {}  # each dispatcher once (the modules import each other's)
for module in (back_substitution, blocks, chain_runs, forward_sweep, residual, samples, womersley, bessel_ratio):
    for name, value in vars(module).items():
        if isinstance(value, numba.core.dispatcher.Dispatcher):
            kernels_seen.setdefault(id(value), (module, name, value))
def form(t):
    return ("none" if isinstance(t, numba.types.NoneType) else "table" if isinstance(t, numba.types.Array)
            else "tuple" if isinstance(t, numba.types.BaseTuple) else str(t))


for module, name, value in kernels_seen.values():
    signatures = value.signatures
    parameters = list(inspect.signature(value.py_func).parameters)
    xz = parameters.index("xz") if "xz" in parameters else -1
    if xz >= 0:
        print("forms", name, *sorted(form(sig[xz]) for sig in signatures))
    if len(signatures) < 2:
        continue
    differ = {i for i in range(len(signatures[0])) if len({sig[i] for sig in signatures}) > 1}
    forms = [form(sig[xz]) for sig in signatures] if xz >= 0 else []
    # allowed: xz as None (an affine tree), the table (the tabulated path) and a tuple (the fused kernel's φ and
    # map), each once, nothing else
    if not (differ == {xz} and len(set(forms)) == len(forms) and set(forms) <= {"none", "table", "tuple"}):
        print(module.__name__, name, signatures)
print("checked")
"""

# the kernels on the fused kernels' way that take ``xz``, by the forms the solves above compile: the forward sweep
# and the run functions in all three (an affine tree's None, a Womersley tree's table for one block of frequencies,
# its fused tuple), the chosen sites' back substitution as None (the bifurcation) and tuple (the fused sites); the
# every-node back substitution is inlined in both every-node groups (back_substitution._back_full_inlined); the
# backward error keeps its one signature (the fused every-node kernel hands it a block's table,
# womersley._block_table, and the block's rows of the rest)
TUPLE_FORMS = {"_back_sites": ["none", "tuple"],
               "_chain_run_marked": ["none", "table", "tuple"],
               "_chain_run_scales": ["none", "table", "tuple"], "_chain_run_states": ["none", "table", "tuple"],
               "_sweep": ["none", "table", "tuple"], "_sweep_segment": ["none", "table", "tuple"]}
# the tabulated path's every-node group: an affine tree's form and the table's (TreePlan.affine)
AFFINE_AND_TABLE = ["_group_full"]


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
def test_every_kind_of_solve_compiles_each_kernel_once(tmp_path):
    environment = dict(os.environ, NUMBA_CACHE_DIR=str(tmp_path))
    done = subprocess.run([sys.executable, "-c", SCRIPT], cwd=ROOT, env=environment, capture_output=True, text=True,
                          timeout=1800)
    assert done.returncode == 0, done.stderr
    lines = done.stdout.strip().splitlines()
    assert lines[-1] == "checked", done.stdout
    assert all(line.startswith("forms ") for line in lines[:-1]), done.stdout
    forms = {line.split()[1]: line.split()[2:] for line in lines[:-1]}
    assert {name: kinds for name, kinds in forms.items() if "tuple" in kinds} == TUPLE_FORMS, done.stdout
    for name in AFFINE_AND_TABLE:
        assert forms[name] == ["none", "table"], (name, done.stdout)
    # the tabulated input-only and chosen-sites groups are solved here on affine trees only
    assert forms["_group_input"] == forms["_group_sites"] == ["none"], done.stdout
    # both every-node groups inline the back substitution (back_substitution._back_full_inlined): the kernel itself
    # is compiled only for the block split over two threads, here the long tube's (affine)
    assert forms["_back_full"] == ["none"] and forms["_back_full_inlined"] == [], done.stdout
