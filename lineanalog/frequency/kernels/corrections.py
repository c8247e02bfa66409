"""Where the sweep's series corrections come from: a table of them, or the Womersley map and one φ per area.

The kernels add to a branch's z = R + jωL a correction of column ``zcol[k]`` that is not affine in jω.  ``xz``
is either

- a (frequencies × columns) complex table (the tabulated path, :func:`lineanalog.frequency.compiled_tree._plan_tables`),
  read at row ``fi[i]`` for lane i; or
- a tuple ``(phi, indptr, indices, data)``: ``phi`` (2, areas × LANES) the block's Womersley factors, real
  parts of area d at lane i at ``phi[0, d LANES + i]``, imaginary at ``phi[1, d LANES + i]``, and the CSR
  Womersley map whose row ``col`` holds the terms R_k of that column
  (:mod:`lineanalog.frequency.kernels.womersley`: input only, every node, chosen sites).  The column's value
  Σ R_k φ is then summed in the map's order from 0, for all lanes at once, as
  :func:`lineanalog.physics.bessel_ratio._viscous_rows` sums it into the table: the same operations in the same
  order, so the same bits, without a table of frequencies × columns written and read back.

or None: an affine tree (no tabulated series part, and no tabulated shunt part inside a run,
:attr:`lineanalog.frequency.compiled_tree.TreePlan.affine`), whose kernels then never read a correction.

numba picks the form by the type of ``xz`` when it compiles a kernel (:func:`_load_z`, :func:`_add_z`,
:func:`_add_table_z`): the tabulated path's kernels compile the table's form, the same loops as before; the tuple
is a specialisation of its own, and None one without the tabulated steps (the run functions drop them with
numba's dead-branch pruning), the smaller compile of an affine tree's first solve (issue 24).
"""

from __future__ import annotations

import numpy as np
from numba.core import types
from numba.extending import overload

from lineanalog.frequency.kernels.compilation import _W


def _load_z(xz, fi, col, out, row):
    """Column ``col``'s correction of every lane into rows ``row`` (real) and ``row + 1`` (imaginary) of the flat
    ``out`` (rows of LANES).  A stub: the compiled forms are chosen by :func:`_load_z_forms`."""
    raise NotImplementedError("compiled only")


def _add_z(xz, fi, col, out, row, scratch):
    """``out`` rows ``row``, ``row + 1`` += column ``col``'s correction (the sum formed in rows ``scratch``,
    ``scratch + 1`` first where it is not tabulated).  A stub: see :func:`_add_z_forms`."""
    raise NotImplementedError("compiled only")


def _add_table_z(xz, fi, col, rows, row):
    """``rows[row]``, ``rows[row + 1]`` (2-D, a lane per column) += column ``col``'s tabulated correction.  A stub:
    see :func:`_add_table_z_forms`."""
    raise NotImplementedError("compiled only")


@overload(_load_z, inline="always")
def _load_z_forms(xz, fi, col, out, row):
    if isinstance(xz, types.NoneType):  # an affine tree: no column is ever asked for
        return lambda xz, fi, col, out, row: None
    if isinstance(xz, types.Array):
        def table(xz, fi, col, out, row):
            for i in range(_W):
                z = xz[fi[i], col]
                out[row * _W + i] = z.real
                out[(row + 1) * _W + i] = z.imag
        return table

    def summed(xz, fi, col, out, row):
        phi, indptr, indices, data = xz
        # unsigned offsets: for a signed index numba adds a select for negative values, and LLVM then leaves the
        # lane loops unvectorised (as kernels/__init__ notes)
        re = np.uint64(row) * np.uint64(_W)
        im = re + np.uint64(_W)
        start = indptr[col]
        stop = indptr[col + 1]
        if start == stop:
            for i in range(_W):
                out[re + np.uint64(i)] = 0.0
                out[im + np.uint64(i)] = 0.0
            return
        # the map's order, from 0, as _viscous_rows sums them (0 + the first term written out: it is not the
        # first term itself where that is −0)
        w = data[start]
        d = np.uint64(indices[start]) * np.uint64(_W)  # the area's first lane in each plane
        if stop - start == 2:  # most columns (a cell's two halves, or two cells' meeting): one pass, no reload
            w2 = data[start + 1]
            d2 = np.uint64(indices[start + 1]) * np.uint64(_W)
            for i in range(_W):
                out[re + np.uint64(i)] = (0.0 + w * phi[0, d + np.uint64(i)]) + w2 * phi[0, d2 + np.uint64(i)]
                out[im + np.uint64(i)] = (0.0 + w * phi[1, d + np.uint64(i)]) + w2 * phi[1, d2 + np.uint64(i)]
            return
        for i in range(_W):
            out[re + np.uint64(i)] = 0.0 + w * phi[0, d + np.uint64(i)]
            out[im + np.uint64(i)] = 0.0 + w * phi[1, d + np.uint64(i)]
        for j in range(start + 1, stop):
            w = data[j]
            d = np.uint64(indices[j]) * np.uint64(_W)
            for i in range(_W):
                out[re + np.uint64(i)] += w * phi[0, d + np.uint64(i)]
                out[im + np.uint64(i)] += w * phi[1, d + np.uint64(i)]
    return summed


@overload(_add_z, inline="always")
def _add_z_forms(xz, fi, col, out, row, scratch):
    if isinstance(xz, types.NoneType):  # an affine tree: no column is ever asked for
        return lambda xz, fi, col, out, row, scratch: None
    if isinstance(xz, types.Array):
        def table(xz, fi, col, out, row, scratch):
            for i in range(_W):
                z = xz[fi[i], col]
                out[row * _W + i] += z.real
                out[(row + 1) * _W + i] += z.imag
        return table

    def summed(xz, fi, col, out, row, scratch):
        _load_z(xz, fi, col, out, scratch)
        re = np.uint64(row) * np.uint64(_W)
        sre = np.uint64(scratch) * np.uint64(_W)
        for i in range(_W):
            out[re + np.uint64(i)] += out[sre + np.uint64(i)]
            out[re + np.uint64(_W + i)] += out[sre + np.uint64(_W + i)]
    return summed


@overload(_add_table_z, inline="always")
def _add_table_z_forms(xz, fi, col, rows, row):
    if isinstance(xz, types.NoneType):  # an affine tree: no column is ever asked for
        return lambda xz, fi, col, rows, row: None

    if isinstance(xz, types.Array):
        def table(xz, fi, col, rows, row):
            for i in range(_W):
                z = xz[fi[i], col]
                rows[row, i] += z.real
                rows[row + 1, i] += z.imag
        return table

    def summed(xz, fi, col, rows, row):
        # the sum Σ R_k φ in the map's order from 0, as _load_z's summed form (and _viscous_rows) forms it, then
        # added: the table's form adds that same value
        phi, indptr, indices, data = xz
        start = indptr[col]
        stop = indptr[col + 1]
        if stop - start == 2:  # most columns: one pass
            w = data[start]
            w2 = data[start + 1]
            d = np.uint64(indices[start]) * np.uint64(_W)
            d2 = np.uint64(indices[start + 1]) * np.uint64(_W)
            for i in range(_W):
                lane = np.uint64(i)
                rows[row, i] += (0.0 + w * phi[0, d + lane]) + w2 * phi[0, d2 + lane]
                rows[row + 1, i] += (0.0 + w * phi[1, d + lane]) + w2 * phi[1, d2 + lane]
            return
        for i in range(_W):
            lane = np.uint64(i)
            sr = 0.0
            si = 0.0
            for j in range(start, stop):
                w = data[j]
                d = np.uint64(indices[j]) * np.uint64(_W)
                sr += w * phi[0, d + lane]
                si += w * phi[1, d + lane]
            rows[row, i] += sr
            rows[row + 1, i] += si
    return summed
