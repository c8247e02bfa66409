"""The kernels' cache stamp covers every lineanalog module whose code the kernels compile in.

numba stamps a cached function with the source file that defines it; the kernels' own stamp
(:func:`lineanalog.frequency.kernels.compilation.package_stamp`) widens that to the whole package and to
:data:`~lineanalog.frequency.kernels.compilation.COMPILED_IN`.  A lineanalog module imported by a kernel module
and missing there would leave the cached kernels stale after an edit of it (φ's table, say), with no error.
"""

from __future__ import annotations

import hashlib
import os
from pathlib import Path

import pytest
from compiled_imports import LINEANALOG, compiled_in

pytest.importorskip("numba")

from lineanalog.frequency.kernels import compilation  # noqa: E402

PACKAGE = os.path.dirname(os.path.abspath(compilation.__file__))
# modules the kernels (or the modules compiled into them) import for their Python side only: nothing of them is
# compiled into a kernel, so an edit of them cannot leave one stale.  lineanalog.compiled: the thread pool and the
# compile notice; frequency.memory: the result pool the Python wrappers allocate from; cache_stamp: bessel_ratio's
# own cache stamp
PYTHON_SIDE = {"compiled.py", "frequency/memory.py", "cache_stamp.py"}


def test_every_module_the_kernels_compile_in_is_stamped():
    """The kernels' imports outside their package, and the imports of every such module that holds compiled code
    itself (its constants are frozen into the machine code): all stamped, bar the Python-side ones."""
    kernels = {f"frequency/kernels/{name}" for name in os.listdir(PACKAGE) if name.endswith(".py")}
    reached = compiled_in(kernels, PYTHON_SIDE)
    assert "physics/bessel_ratio.py" in reached  # the walk reaches φ's evaluation: it can find a missing module
    assert reached == set(compilation.COMPILED_IN)


def test_the_stamp_hashes_those_files_and_the_package():
    files = compilation.stamped_files()
    assert all(os.path.isfile(path) for path in files)
    assert {os.path.relpath(path, LINEANALOG).replace(os.sep, "/") for path in files} >= set(compilation.COMPILED_IN)
    digest = hashlib.sha256()
    for path in files:  # the stamp is these files' contents: an edit of φ's table changes it
        digest.update(os.path.basename(path).encode() + b"\0" + Path(path).read_bytes() + b"\0")
    assert compilation.package_stamp() == digest.hexdigest()
