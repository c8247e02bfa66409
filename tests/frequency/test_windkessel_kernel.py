"""The compiled Windkessel admittance (lineanalog.frequency.kernels.windkessel_admittance) against the numpy form
it replaces in lineanalog.frequency.assembly._boundary: the same bits.

Bit for bit, not within a rounding bound, because both make every value by the same IEEE operations in the same
order: w² = ω·ω; D = R·R + w²·(τ1·τ1); Re = (R + w²·(τ1·τ2)) / D; Im = (ω·R2²C) / D, with R = R1 + R2,
τ1 = R1R2C, τ2 = R2C and R2²C made once in numpy for both (assembly._terminal_setup).  numpy's ufuncs round each
operation once; numba compiles without fastmath, so LLVM may neither fuse a product and a sum into a multiply-add
nor reassociate, and its SIMD form of the loop does each lane's operations as the scalar code would.  Each
path is the real one: assembly's numpy branch is taken by making ``compiled_module`` give None there.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest

import lineanalog
from lineanalog.circuit.cells import build_circuit
from lineanalog.frequency import assembly
from lineanalog.model.boundary import Windkessel

pytest.importorskip("numba")


def _random_windkessels(network, seed):
    """The tree's 28 Windkessels replaced by random ones spanning five decades of R1, R2 and C (SI), with R1 = 0
    (R2 ∥ C) and C = 0 (a resistance) among them, so that every term of the formula dominates somewhere."""
    rng = np.random.default_rng(seed)
    nodes = [node for node, t in network.terminations.items() if isinstance(t, Windkessel)]
    r1 = 10.0 ** rng.uniform(6, 11, len(nodes))
    r2 = 10.0 ** rng.uniform(7, 12, len(nodes))
    c = 10.0 ** rng.uniform(-13, -8, len(nodes))
    r1[0] = 0.0
    c[1] = 0.0
    kessels = {node: Windkessel(float(a), float(b), float(k)) for node, a, b, k in zip(nodes, r1, r2, c)}
    return dataclasses.replace(network, terminations={**network.terminations, **kessels}), nodes


def _admittance(circuit, f, monkeypatch, compiled):
    with monkeypatch.context() as patch:
        if not compiled:  # assembly's own numpy branch
            patch.setattr(assembly, "compiled_module", lambda name, seconds: None)
        else:  # the kernel, whatever the size of the call
            import lineanalog.frequency.kernels as kernels

            patch.setattr(assembly, "compiled_module", lambda name, seconds: kernels)
        boundary = assembly._boundary(circuit, f, 2 * np.pi * f)
    return boundary.admittance


@pytest.mark.parametrize("seed", [0, 1])
def test_the_compiled_windkessel_admittance_is_the_numpy_form_bit_for_bit(monkeypatch, seed):
    network, nodes = _random_windkessels(lineanalog.examples.load("stergiopulos1992-55"), seed)
    assert len(nodes) == 28
    circuit = build_circuit(network, 10.0, warn_cutoff=False)
    f = np.r_[0.0, np.logspace(-3, 5, 97)]  # ω τ1 from far below 1 to far above: either term of D dominates
    numpy_form = _admittance(circuit, f, monkeypatch, compiled=False)
    compiled = _admittance(circuit, f, monkeypatch, compiled=True)
    assert np.array_equal(compiled.view(float), numpy_form.view(float))

    # the data tell orders of operations apart: the same quotients formed as products with 1/D differ in some bits
    boundary_nodes = list(assembly._boundary(circuit, f[:1], 2 * np.pi * f[:1]).nodes)
    columns = [boundary_nodes.index(circuit.node_index[node]) for node in nodes]
    r1, r2, c = (np.array([getattr(network.terminations[node], name) for node in nodes])
                 for name in ("r1", "r2", "compliance"))
    total, tau1, tau2 = r1 + r2, r1 * r2 * c, r2 * c
    w = (2 * np.pi * f)[:, None]
    reciprocal = 1.0 / (total * total + (w * w) * (tau1 * tau1))
    kernel = compiled[:, columns]
    assert np.array_equal(kernel.real, (total + (w * w) * (tau1 * tau2)) / (total * total + (w * w) * (tau1 * tau1)))
    assert not np.array_equal(kernel.real, (total + (w * w) * (tau1 * tau2)) * reciprocal)
    assert not np.array_equal(kernel.imag, (w * ((r2 * r2) * c)) * reciprocal)
