"""A pytest plugin that lists the pytest.approx comparisons whose tolerance is set by approx's default absolute
tolerance (1e-12) rather than the relative one a test states: approx(x, rel=r) accepts |a − x| ≤ max(r |x|, 1e-12),
so for a small SI value (a flow of 1e-6 m³/s, a compliance of 1e-9) a stated rel=1e-12 is in fact a bound of
1e-12 absolute, and may be vacuous.  It changes no result; it writes one line per such call site to the file named
by APPROX_AUDIT (default approx_audit.txt).

    APPROX_AUDIT=/tmp/audit.txt python -m pytest -p tools.approx_audit tests/...
"""

from __future__ import annotations

import os
import traceback

import numpy as np
import pytest

_seen: set = set()
_original = pytest.approx


def _audited(expected, rel=None, abs=None, nan_ok=False):
    if rel is not None and abs is None:
        try:
            values = np.abs(np.asarray(expected, dtype=complex)).ravel()
        except (TypeError, ValueError):
            values = None
        if values is not None and values.size and np.min(values) * rel < 1e-12:
            frame = traceback.extract_stack(limit=2)[0]
            site = f"{os.path.relpath(frame.filename)}:{frame.lineno}"
            if site not in _seen:
                _seen.add(site)
                with open(os.environ.get("APPROX_AUDIT", "approx_audit.txt"), "a") as out:
                    out.write(f"{site}: rel={rel:g} × |x|min={np.min(values):.3g} < abs 1e-12: {frame.line}\n")
    return _original(expected, rel=rel, abs=abs, nan_ok=nan_ok)


pytest.approx = _audited
