"""The cost of the tree path's backward-error check (lineanalog.frequency.residual, issue 22): a compiled solve of
every node (the circuit built once) with the check and with it replaced by nothing, medians of alternating rounds.

    python benchmarks/residual_check.py [--rounds 15]
"""

from __future__ import annotations

import argparse
import time

import numpy as np

import lineanalog
from lineanalog.frequency import kernels, residual


def timed(network, f, rounds):
    circuit = lineanalog.solve(network, f=f, backend="compiled").circuit  # compile, build and plan it once
    real_kernel, real_check = kernels.backward_error, residual.check_backward_error
    with_check, without = [], []
    for _ in range(rounds):
        for store, skip in ((with_check, False), (without, True)):
            if skip:
                kernels.backward_error = lambda *args: None
                residual.check_backward_error = lambda *args, **kw: None
            start = time.perf_counter()
            lineanalog.solve(network, f=f, backend="compiled", circuit=circuit)
            store.append(time.perf_counter() - start)
            kernels.backward_error, residual.check_backward_error = real_kernel, real_check
    return float(np.median(with_check)), float(np.median(without))


def main():
    parser = argparse.ArgumentParser()
    parser.add_argument("--rounds", type=int, default=15)
    rounds = parser.parse_args().rounds
    for name in ("stergiopulos1992-55", "adan56"):
        network = lineanalog.examples.load(name)
        for nf in (81, 1000):
            f = np.linspace(0.0, 25.0, nf)
            checked, bare = timed(network, f, rounds)
            print(f"{name:22s} F = {nf:5d}: {1e3 * bare:8.2f} ms without, {1e3 * checked:8.2f} ms with "
                  f"the check ({100 * (checked / bare - 1):+.1f} %)")


if __name__ == "__main__":
    main()
