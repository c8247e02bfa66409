"""What a command's route imports, in fresh processes: the libraries it does not use stay out of ``sys.modules``
(their import is a fixed cost of every start; benchmarks/README.md, "What a run's start costs").  No timings."""

from __future__ import annotations

import json
import os
import subprocess
import sys

# the libraries no solve and no `run --no-plots` uses (plotting, tables, datasets); scipy.linalg comes with numba's
# start (numba.np.linalg's BLAS check) or the sparse path's LU, never with the numpy tree path
HEAVY = ("matplotlib", "pandas", "xarray", "dask", "numba", "scipy.linalg", "scipy.special", "scipy.optimize")


def _modules_after(code: str) -> list:
    """Which of HEAVY (and the marker ``scipy.special``) the Python ``code`` leaves imported in a fresh process
    with numba disabled (the numpy paths throughout), run from the checkout so that its package is the one
    imported."""
    script = f"import json, sys\n{code}\nprint(json.dumps([m for m in {HEAVY!r} if m in sys.modules]))"
    env = dict(os.environ, LINEANALOG_NO_NUMBA="1")
    done = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, env=env, check=True,
                          cwd=os.path.dirname(os.path.dirname(os.path.abspath(__file__))))
    return json.loads(done.stdout.strip().splitlines()[-1])


def test_run_no_plots_on_a_tree_imports_no_plotting_table_or_special_functions(tmp_path):
    """`lineanalog run bifurcation --no-plots` (its estimate, residual, CSV and NPZ): none of HEAVY."""
    code = (f"from lineanalog.cli import main\n"
            f"assert main(['run', 'bifurcation', '--no-plots', '-o', {str(tmp_path / 'out')!r}]) == 0")
    assert _modules_after(code) == []


def test_womersley_cells_below_alpha_128_need_no_scipy_special():
    """The 55-artery tree has Womersley losses (α ≤ 85 at its 20 Hz): its cell counts and a numpy solve at its
    highest frequencies form w from φ's fitted series, so scipy.special is not imported; a vessel at α > 128
    takes jve, which imports it (so the check can fail)."""
    solve = ("import lineanalog\n"
             "network = lineanalog.examples.load('stergiopulos1992-55')\n"
             "lineanalog.solve(network, network.frequencies[-2:], backend='numpy')")
    assert _modules_after(solve) == []
    above = ("from lineanalog.physics import losses\n"
             "losses.womersley_series_impedance_per_length(1e-4, 5e3, 1050.0, 0.004)")  # α ≈ 204
    assert _modules_after(above) == ["scipy.special"]
