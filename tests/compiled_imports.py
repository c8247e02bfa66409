"""The lineanalog modules compiled into a set of numba-compiled modules, read from their imports (for the tests of
the cache stamps: tests/frequency/test_kernel_stamp.py, tests/physics/test_bessel_ratio_stamp.py).

numba stamps a cached function with the file that defines it; a stamp that also hashes the modules compiled into
it (:mod:`lineanalog.cache_stamp`, :mod:`lineanalog.frequency.kernels.compilation`) must list every one of them,
or an edit of one leaves the cached functions stale with no error.  :func:`compiled_in` finds them: the compiled
modules' lineanalog imports, and the imports of every such module that holds compiled code itself (its
constants and functions are frozen into the machine code with it).
"""

from __future__ import annotations

import ast
import os
from pathlib import Path

import lineanalog

LINEANALOG = os.path.dirname(os.path.abspath(lineanalog.__file__))


def module_file(name: str) -> str | None:
    """lineanalog/'s relative path of the lineanalog module ``name`` (dotted), or None."""
    parts = name.split(".")
    if parts[0] != "lineanalog" or len(parts) < 2:
        return None
    relative = "/".join(parts[1:])
    for candidate in (relative + ".py", relative + "/__init__.py"):
        if os.path.isfile(os.path.join(LINEANALOG, candidate)):
            return candidate
    return None


def lineanalog_imports(relative: str) -> set[str]:
    """The lineanalog modules the module ``relative`` (to lineanalog/) imports, anywhere in it, as paths relative
    to lineanalog/; ``from lineanalog.a import b`` names lineanalog/a/b.py where b is a module."""
    found = set()
    for node in ast.walk(ast.parse(Path(LINEANALOG, relative).read_text(encoding="utf-8"))):
        if isinstance(node, ast.Import):
            found |= {module_file(alias.name) for alias in node.names}
        elif isinstance(node, ast.ImportFrom) and node.module and node.level == 0:
            for alias in node.names:
                found.add(module_file(f"{node.module}.{alias.name}") or module_file(node.module))
    return found - {None}


def defines_compiled_code(relative: str) -> bool:
    """Whether the module imports numba itself (so holds compiled functions)."""
    tree = ast.parse(Path(LINEANALOG, relative).read_text(encoding="utf-8"))
    return any(alias.name.split(".")[0] == "numba" for node in ast.walk(tree) if isinstance(node, ast.Import)
               for alias in node.names) or any(isinstance(node, ast.ImportFrom) and (node.module or "").split(".")[0]
                                               == "numba" for node in ast.walk(tree))


def compiled_in(modules: set[str], python_side: set[str]) -> set[str]:
    """The modules outside ``modules`` (paths relative to lineanalog/) that they import, and, for every such
    module that holds compiled code itself, its imports in turn; ``python_side`` (modules imported for the
    Python side only, whose code no compiled function takes in) left out."""
    reached, todo = set(), sorted(modules)
    while todo:
        for module in lineanalog_imports(todo.pop()) - modules - python_side - reached:
            reached.add(module)
            if defines_compiled_code(module):  # its own imports are compiled in with it
                todo.append(module)
    return reached
