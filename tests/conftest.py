"""Shared test helpers: the physics invariants checked after every solve, the observed order of accuracy, the Dask
tests' cluster, and where the repository and the shared reference data are.  The test networks are built in
``networks.py`` beside this file."""

from __future__ import annotations

import os
from pathlib import Path

import numpy as np
import pytest

# The command line shows a warning and goes on (lineanalog.cli._run), so a test calling cli.main would pass whatever
# a command warned: strict, the suite's "error" filter (pyproject) raises it out of main like any library call, and
# a test that means to provoke a warning asserts it with pytest.warns.  Subprocesses inherit it, and with the
# interpreter's own filters still print a UserWarning once.
os.environ["LINEANALOG_STRICT_WARNINGS"] = "1"


def check_invariants(solution, rtol=1e-12) -> None:
    """Physics that every solve must satisfy, whatever the network.

    - Kirchhoff's current law at every circuit node and the branch law on every branch: rounding level, so 1e-12
      relative to the largest flow / pressure (a few hundred operations per unknown at most).
    - Flow conservation at every network node from the vessel end flows (junctions, terminals, source).
    - Passivity: Re Z_in >= 0 at the source (a passive network absorbs power); a negative value beyond rounding of
      |Z_in| would mean energy created.
    """
    kcl, law = solution.residual()
    assert kcl < rtol and law < rtol, f"circuit residuals {kcl:.2e}, {law:.2e}"
    imbalance = solution.flow_imbalance()
    assert np.max(imbalance) < rtol, f"flow imbalance {np.max(imbalance):.2e} at a network node"
    z = solution.input_impedance()
    finite = np.isfinite(z)
    assert np.all(z[finite].real >= -1e-12 * np.abs(z[finite])), f"Re Z_in < 0: {z[finite].real.min()}"


@pytest.fixture
def invariants():
    return check_invariants


def observed_order(h, errors) -> float:
    """Least-squares slope of log(error) against log(h)."""
    return float(np.polyfit(np.log(h), np.log(errors), 1)[0])


def fitted_slope(h, errors) -> tuple[float, float]:
    """Least-squares slope of log(error) against log(h), and its 99 % confidence half-width: t(0.995, n − 2) times
    the slope's standard error from the fit's residuals (n ≥ 4 points).

    For asymptotic expansions whose next terms are not known in closed form (the theory's β expansions, difference
    formulas on irregular grids): the residuals measure how far the points depart from one power law over the
    range used, which is what the pre-asymptotic terms do; a power law of another order leaves small residuals and
    fails.  Each test also asks the window to be narrow enough to tell the order from its neighbours.
    """
    from scipy import stats

    x, y = np.log(np.asarray(h, dtype=float)), np.log(np.asarray(errors, dtype=float))
    assert x.size >= 4, "a standard error needs two residual degrees of freedom"
    coefficients = np.polyfit(x, y, 1)
    residuals = y - np.polyval(coefficients, x)
    standard_error = np.sqrt(np.sum(residuals**2) / (x.size - 2) / np.sum((x - x.mean()) ** 2))
    return float(coefficients[0]), float(stats.t.ppf(0.995, x.size - 2) * standard_error)


def slope_contamination(h, contamination) -> float:
    """How far the terms beyond the leading one can move a least-squares slope of log(error) against log(h).

    With error_i = C h_i^p (1 + δ_i), log error_i = log C + p x_i + log(1 + δ_i) (x = log h), and the fitted slope
    is p + Σ (x_i − x̄) log(1 + δ_i) / Σ (x_i − x̄)²; with |δ_i| ≤ d_i (``contamination``, each test's next term of
    its error expansion relative to the leading one, d_i < 1) that is within Σ |x_i − x̄| |log(1 − d_i)| /
    Σ (x_i − x̄)² of p.  The same window holds for a slope against log(1/h) or log(N).
    """
    x = np.log(np.asarray(h, dtype=float))
    d = np.asarray(contamination, dtype=float) * np.ones_like(x)
    assert np.all((d >= 0) & (d < 1)), d
    centred = np.abs(x - x.mean())
    return float(np.sum(centred * -np.log1p(-d)) / np.sum(centred ** 2))


# The repository's root (tests/ is one folder below it), whatever sub-folder of tests/ a test sits in.
REPOSITORY = Path(__file__).resolve().parents[1]
# The published models and tables the tests read, copied into the repository with their provenance (data/README.md):
# a fresh clone has them, so no test skips for want of a file.
REFERENCE_DATA = REPOSITORY / "data"



def solve_agreement_bound(solution) -> float:
    """2 m ε max_f κ₁(A_f): how far two backward-stable direct solves (LU with partial pivoting, double precision)
    of the MNA systems A_f of ``solution``'s circuit may differ, relative to the solution.

    Each solve's backward error is at most about m ε (m unknowns; the growth factors of partial pivoting are small
    on these matrices), so each forward error is below m ε κ₁(A_f) and their difference below twice that.
    κ₁ = ‖A‖₁ ‖A⁻¹‖₁, the second factor by Hager–Higham's estimate (scipy's onenormest, a lower bound within a small
    factor: doubled here).
    """
    import scipy.sparse.linalg as spla

    from lineanalog.frequency.assembly import assemble
    from lineanalog.frequency.sparse import MNASystem

    system = MNASystem(solution.circuit, assemble(solution.circuit, solution.f))
    worst = 0.0
    for i in range(solution.f.size):
        matrix = system.matrix(i)
        lu = spla.splu(matrix)
        inverse = spla.LinearOperator(matrix.shape, matvec=lu.solve, rmatvec=lambda x, lu=lu: lu.solve(x, "H"),
                                      dtype=complex)
        norm = float(abs(matrix).sum(axis=0).max())
        worst = max(worst, norm * 2 * spla.onenormest(inverse))
    return 2 * system.size * np.finfo(float).eps * worst


def _equations(solution, increments=False):
    """The circuit equations at ``solution``'s frequencies in extended precision: (excitation, residual rows,
    their scales |A||x̂| + |b|, the free nodes), the rows KCL at the free nodes then the branch law.

    ``increments``: the scale of node n's KCL row widened by |y_n| times the largest branch-law scale
    |P_from| + |P_to| + |z_b Q_b| of a branch b at n.  A solver that forms P_n as an increment of its neighbour's
    pressure, P_n = P_p + P_p τ with P_p τ = −z_b Q_b (the compiled back substitution, kernels._back_lanes: one
    complex product and a sum), rounds P_n by a few ε of that branch's terms, not of |P_n|; where they cancel
    (|P_n| ≪ |P_p|, a coarse cell at a high frequency) the rounding is within the branch law's budget but
    enters node n's KCL through y_n P_n, and through every other flow at n formed from P_n (the branches below
    it: Q_b = P_n Y_b), each by the same relative amount, widest/|P_n| times its ε — so those flows' terms are
    widened by that ratio too.  (Found by hypothesis: seven one-cell lossless vessels at 1 Hz, P_n = 0.022 P_p at
    a π junction above an open end: 31 ε on the narrower scale against a budget of 31.0 ε, 0.7 ε on this one.)"""
    from lineanalog.frequency.assembly import assemble

    c = solution.circuit
    excitation = assemble(c, solution.f)
    wide = np.clongdouble
    p, q = solution.pressure_nodes.astype(wide), solution.branch_flow.astype(wide)
    y, z, j = (excitation.shunt.astype(wide), excitation.series.astype(wide), excitation.injection.astype(wide))
    kcl, kcl_scale = y * p - j, np.abs(y * p) + np.abs(j)
    for nodes, sign in ((c.branch_from, 1), (c.branch_to, -1)):
        np.add.at(kcl.T, nodes, sign * q.T)
        np.add.at(kcl_scale.T, nodes, np.abs(q.T))
    free = np.ones(c.n_nodes, dtype=bool)
    free[list(excitation.fixed)] = False
    law = p[:, c.branch_from] - p[:, c.branch_to] - z * q
    law_scale = np.abs(p[:, c.branch_from]) + np.abs(p[:, c.branch_to]) + np.abs(z * q)
    if increments:
        widest = np.zeros(kcl_scale.shape, dtype=law_scale.dtype)
        for nodes in (c.branch_from, c.branch_to):
            np.maximum.at(widest.T, nodes, law_scale.T)
        # the branch that sets node n's widest scale is the one P_n was formed along; every other flow at n is
        # formed from P_n (Q = P_n × the admittance below it) and carries P_n's error too
        absq = np.abs(q)
        widest_at_from = np.take_along_axis(widest, np.broadcast_to(c.branch_from, law_scale.shape), axis=1)
        widest_at_to = np.take_along_axis(widest, np.broadcast_to(c.branch_to, law_scale.shape), axis=1)
        formed_from = np.zeros(kcl_scale.shape, dtype=law_scale.dtype)
        np.add.at(formed_from.T, c.branch_from, np.where(law_scale < widest_at_from, absq, 0).T)
        np.add.at(formed_from.T, c.branch_to, np.where(law_scale < widest_at_to, absq, 0).T)
        pressure = np.abs(p)
        with np.errstate(divide="ignore", invalid="ignore"):
            stretch = np.where(pressure > 0, widest / pressure, 0)
        kcl_scale = kcl_scale + np.abs(y) * widest + formed_from * stretch
    residual = np.concatenate([kcl[:, free], law], axis=1)
    scale = np.concatenate([kcl_scale[:, free], law_scale], axis=1)
    return excitation, np.abs(residual).astype(float), scale.astype(float), np.flatnonzero(free)


def backward_error(solution, increments=False) -> np.ndarray:
    """The componentwise (Oettli–Prager) backward error of ``solution`` as a solution of its circuit's equations,
    per frequency: ω = max_i |r_i| / (|A| |x̂| + |b|)_i over the equations i, r = b − A x̂.

    The equations are the general solver's (sparse.MNASystem, before its scaling, which leaves ω unchanged):
    Kirchhoff's current law y_n P_n + Σ ±Q_b = J_n at every free node and the branch law P_from − P_to − z_b Q_b
    = 0, with the element values of ``assemble``.  ω is the smallest δ for which x̂ solves equations whose every
    coefficient and right-hand side is off by at most δ of itself (Higham, Accuracy and Stability of Numerical
    Algorithms, thm. 7.3, Oettli–Prager): what a solver's rounding, and any element value it forms in its own
    way, amounts to.  The residual is formed in np.clongdouble (64-bit mantissa on x86), so its own rounding is
    far below ε.
    ``increments``: the KCL rows measured on the wider scale of a solver that forms pressures as increments
    (:func:`_equations`).
    """
    _, residual, scale, _ = _equations(solution, increments)
    with np.errstate(invalid="ignore", divide="ignore"):  # 0/0: a row with nothing in it (no flow, no pressure)
        ratio = np.where(scale > 0, residual / scale, 0.0)
    return ratio.max(axis=1, initial=0.0)


def tree_backward_error_budget(circuit) -> float:
    """ω that the tree elimination (either backend) may reach on ``circuit``: (d + 4) ε, d the most branches at
    one node.  Its back substitution meets each equation with one rounded operation per term: a node's KCL is a
    sum of d flows and y P ((d + 1) ε of its terms: Higham, Accuracy and Stability of Numerical Algorithms, §4.2),
    y P and z Q complex products (√2 γ₂ ≈ 3ε); the branch law is a product and two sums, within the same.
    Measured ≤ 1.6 ε on every bundled tree."""
    degree = np.bincount(np.concatenate([circuit.branch_from, circuit.branch_to]), minlength=circuit.n_nodes)
    return float((degree.max() + 4) * np.finfo(float).eps)


DENSE_BOUND_SIZE = 300  # unknowns up to which forward_error_bound forms A⁻¹ (dense, exact); above, Hager–Higham


def forward_error_bound(solution, eta=None, increments=False) -> tuple[np.ndarray, np.ndarray]:
    """Bounds on max_n |P_n − P̂_n| and max_b |Q_b − Q̂_b| per frequency, (P, Q) the exact solution of the circuit
    equations (those of :func:`backward_error`) and (P̂, Q̂) ``solution``'s.

    With x the exact and x̂ the computed unknowns, x − x̂ = A⁻¹ r (r = b − A x̂), so |x − x̂| ≤ |A⁻¹| |r|
    componentwise (Higham, §7.2; the bound LAPACK's xGERFS returns as FERR).  Two uses:

    - ``eta=None``: a posteriori, from ``solution``'s own residual (formed in extended precision, its rounding
      added).  It holds for any x̂ whatever, so it bounds a reference solution's error (the sparse LU's); it cannot
      test the solution it is computed from.
    - ``eta`` a backward error budget (e.g. :func:`tree_backward_error_budget`): a solver whose componentwise
      backward error is at most η (on the scale ``increments`` chooses, :func:`_equations`) has
      |r| ≤ η (|A| |x̂| + |b|), hence the forward bound η |A⁻¹| (|A| |x̂| + |b|) —
      η times Skeel's componentwise condition cond(A, x) ‖x‖.  Two solvers of budgets η₁, η₂ then agree within
      the sum of their bounds; a difference beyond it means one of them broke its budget.  This is tight where
      the rigorous normwise 2 m ε κ(A) is not: it takes the solution's own sizes, not the worst right-hand side.

    |A⁻¹| v is formed exactly (dense inverse) up to :data:`DENSE_BOUND_SIZE` unknowns; above, its largest entry
    over the pressure rows and over the flow rows is the ∞-norm of A⁻¹ diag(v) restricted to them, estimated by
    Hager–Higham (scipy's onenormest, a lower bound, exact on most matrices and rarely off by more than a factor
    of 3 [Higham & Tisseur 2000]; doubled here: on the bundled networks below 600 unknowns the doubled estimate
    was exactly twice the dense value).  Both are to first order: A⁻¹ is itself computed, with relative
    error about κ ε, negligible wherever the bound is small.
    """
    import scipy.sparse.linalg as spla

    from lineanalog.frequency.sparse import MNASystem

    excitation, residual, scale, free = _equations(solution, increments)
    system = MNASystem(solution.circuit, excitation)
    assert np.array_equal(system.free, free)
    if eta is None:  # the residual's own rounding in extended precision: a few units of 2⁻⁶⁴ of its terms
        weights = residual + 8 * float(np.finfo(np.longdouble).eps) * scale
    else:
        weights = eta * scale
    # the MNA system scales KCL rows by Z_ref and takes Z_ref Q as unknowns
    k, m = free.size, system.size
    weights = weights * np.concatenate([np.full(k, system.z_ref), np.ones(m - k)])
    p_bound, q_bound = np.zeros(solution.f.size), np.zeros(solution.f.size)
    for i in range(solution.f.size):
        matrix, w = system.matrix(i), weights[i]
        if m <= DENSE_BOUND_SIZE:
            e = np.abs(np.linalg.inv(matrix.toarray())) @ w
            p_bound[i], q_bound[i] = e[:k].max(initial=0.0), e[k:].max() / system.z_ref
            continue
        lu = spla.splu(matrix)
        for rows, out, divisor in ((slice(0, k), p_bound, 1.0), (slice(k, m), q_bound, system.z_ref)):
            mask = np.zeros(m)
            mask[rows] = 1.0
            # ‖S A⁻¹ diag(w)‖∞ = ‖diag(w) A⁻ᴴ S‖₁, S the mask of the rows
            adjoint = spla.LinearOperator(
                (m, m), dtype=complex, matvec=lambda x, lu=lu, mask=mask, w=w: w * lu.solve(mask * np.ravel(x), "H"),
                rmatvec=lambda x, lu=lu, mask=mask, w=w: mask * lu.solve(w * np.ravel(x)))
            out[i] = 2 * spla.onenormest(adjoint) / divisor if mask.any() else 0.0
    return p_bound, q_bound


def flow_sample_bound(solution, p_bound, q_bound, data=0.0) -> np.ndarray:
    """A bound on max_s |q_s − q̂_s| per frequency from bounds on the errors of P and Q (:func:`forward_error_bound`):
    a flow sample is q_s = Q_b + w y_c P_n (assembly.flow_samples), so |Δq_s| ≤ |ΔQ_b| + |w y_c| |ΔP_n| plus the
    rounding of forming it, a complex product and a sum (4ε of |Q_b| + |w y_c P_n|), and ``data``, the relative
    difference of the y_c a solver uses from assemble's, times |w y_c P_n|."""
    from lineanalog.frequency.assembly import assemble

    c = solution.circuit
    shunt = np.abs(c.sample_weight * assemble(c, solution.f).cell_shunt[:, c.sample_cell])
    shunt = np.where(c.sample_node >= 0, shunt, 0.0)
    terms = np.abs(solution.branch_flow[:, c.sample_branch]), shunt * np.abs(
        solution.pressure_nodes[:, np.maximum(c.sample_node, 0)])
    rounding = 4 * np.finfo(float).eps * (terms[0] + terms[1]) + data * terms[1]
    return q_bound + shunt.max(axis=1, initial=0.0) * p_bound + rounding.max(axis=1, initial=0.0)


def input_impedance_bound(solution, p_bound, q_bound, data=0.0) -> np.ndarray:
    """A bound on |Z_in − Ẑ_in| per frequency from bounds on the errors of P and Q, to first order: Z = P_s / Q_s,
    so |ΔZ| ≤ |Z| (|ΔP_s| / |P_s| + |ΔQ_s| / |Q_s| + ε), ΔP_s ≤ ``p_bound`` (0 when the source imposes P), ΔQ_s the
    sum of the flow samples of the k vessels at the source (:func:`flow_sample_bound`, k of them, and the k − 1
    additions' (k − 1) ε of their sizes)."""
    from lineanalog.frequency.assembly import assemble

    network = solution.network
    node = network.source.node
    k = len(network.vessels_at(node))
    samples = flow_sample_bound(solution, p_bound, q_bound, data)
    p_s, q_s = np.abs(solution.node_pressure(node)), np.abs(solution.source_flow())
    imposed = solution.circuit.node_index[node] in assemble(solution.circuit, solution.f).fixed
    dp = np.zeros_like(p_bound) if imposed else p_bound
    dq = k * samples + (k - 1) * np.finfo(float).eps * q_s
    z = np.abs(solution.input_impedance())
    with np.errstate(divide="ignore", invalid="ignore"):
        return z * (dp / p_s + dq / q_s + np.finfo(float).eps)


# --- Dask: the study and cohort tests' cluster ---------------------------------------------------------------------
@pytest.fixture(scope="module")
def client():
    """A LocalCluster of two single-threaded worker processes and its client, one per test module that asks."""
    import distributed

    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                                       silence_logs=40)
    with cluster, distributed.Client(cluster) as connection:
        yield connection


@pytest.fixture
def worker_killer(client):
    """``on_chunk``: a run's chunk callback that SIGKILLs the first worker it finds computing a task, once;
    ``killed``: that worker's address, once done; ``pids``: worker address → its process, taken before."""
    import os
    import signal
    from types import SimpleNamespace

    pids = client.run(os.getpid)
    killed = []

    def on_chunk(info):
        if killed:
            return
        busy = [address for address, tasks in client.processing().items() if tasks]
        if busy:
            killed.append(busy[0])
            os.kill(pids[busy[0]], signal.SIGKILL)

    return SimpleNamespace(on_chunk=on_chunk, killed=killed, pids=pids)
