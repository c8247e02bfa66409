"""The discretised circuit: vessels cut into lumped cells, and the hardware-analogue element values.

- :mod:`~lineanalog.circuit.cells`: :func:`build_circuit` — cells (L_k = ∫ρ/A0, C_k = ∫1/E, R_k = ∫8πμ/A0²),
  shapes (T, π, Γ, exact), integer arrays, the cut-off warning;
- :mod:`~lineanalog.circuit.analogue`: Westerhof-style analogues, element values fixed at a design frequency;
- :mod:`~lineanalog.circuit.graph`: the walks of a circuit's graph (tree orders, connected pieces) in
  scipy.sparse.csgraph's orders, without importing it for graphs of ordinary size.

The names of :mod:`lineanalog.circuit.cells` are importable from here too (``lineanalog.circuit.build_circuit``).
May import :mod:`lineanalog.errors`, :mod:`lineanalog.compiled`, :mod:`lineanalog.model` and
:mod:`lineanalog.physics`.
"""

from lineanalog.circuit.cells import *  # noqa: F403  (the public names of 0.1's lineanalog.circuit)
from lineanalog.circuit.cells import __all__  # noqa: F401
