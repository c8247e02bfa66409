"""The kernels' cache stamp covers every lineanalog module whose code the kernels compile in.

numba stamps a cached function with the source file that defines it; the kernels' own stamp
(:func:`lineanalog.frequency.kernels.compilation.package_stamp`) widens that to the whole package and to
:data:`~lineanalog.frequency.kernels.compilation.COMPILED_IN`.  A lineanalog module imported by a kernel module
and missing there would leave the cached kernels stale after an edit of it (φ's table, say), with no error.
"""

from __future__ import annotations

import ast
import hashlib
import os
from pathlib import Path

import pytest

pytest.importorskip("numba")

from lineanalog.frequency.kernels import compilation  # noqa: E402

PACKAGE = os.path.dirname(os.path.abspath(compilation.__file__))
LINEANALOG = os.path.dirname(os.path.dirname(PACKAGE))
# modules the kernels (or the modules compiled into them) import for their Python side only: nothing of them is
# compiled into a kernel, so an edit of them cannot leave one stale.  lineanalog.compiled: the thread pool and the
# compile notice; frequency.memory: the result pool the Python wrappers allocate from
PYTHON_SIDE = {"compiled.py", "frequency/memory.py"}


def _module_file(name: str) -> str | None:
    """lineanalog/'s relative path of the lineanalog module ``name`` (dotted), or None."""
    parts = name.split(".")
    if parts[0] != "lineanalog" or len(parts) < 2:
        return None
    relative = "/".join(parts[1:])
    for candidate in (relative + ".py", relative + "/__init__.py"):
        if os.path.isfile(os.path.join(LINEANALOG, candidate)):
            return candidate
    return None


def _lineanalog_imports(path: str) -> set[str]:
    """The lineanalog modules ``path`` imports (anywhere in it), as paths relative to lineanalog/; ``from
    lineanalog.a import b`` names lineanalog/a/b.py where b is a module."""
    found = set()
    for node in ast.walk(ast.parse(Path(path).read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {_module_file(alias.name) for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                found.add(_module_file(f"{node.module}.{alias.name}") or _module_file(node.module))
    return found - {None}


def _defines_compiled_code(relative: str) -> bool:
    """Whether the module imports numba itself (so holds compiled functions)."""
    tree = ast.parse(Path(LINEANALOG, relative).read_text(encoding="utf-8"))
    return any(alias.name.split(".")[0] == "numba" for node in ast.walk(tree) if isinstance(node, ast.Import)
               for alias in node.names) or any(isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0]
                                               == "numba" for node in ast.walk(tree))


def test_every_module_the_kernels_compile_in_is_stamped():
    """The kernels' imports outside their package, and the imports of every such module that holds compiled code
    itself (its constants are frozen into the machine code): all stamped, bar the Python-side ones."""
    kernels = {f"frequency/kernels/{name}" for name in os.listdir(PACKAGE) if name.endswith(".py")}
    reached, todo = set(), sorted(kernels)
    while todo:
        for module in _lineanalog_imports(os.path.join(LINEANALOG, todo.pop())) - kernels - PYTHON_SIDE - reached:
            reached.add(module)
            if _defines_compiled_code(module):  # its own imports are compiled in with it
                todo.append(module)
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
