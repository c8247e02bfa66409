"""bessel_ratio's cached functions carry a stamp of every lineanalog module compiled into them
(:mod:`lineanalog.cache_stamp`), not numba's stamp of their one file: an edit of φ's sum or table recompiles them.
"""

from __future__ import annotations

import os
import subprocess
import sys
import textwrap

import pytest
from compiled_imports import compiled_in

pytest.importorskip("numba")

from lineanalog import cache_stamp  # noqa: E402
from lineanalog.physics import bessel_ratio  # noqa: E402

# modules bessel_ratio imports for its Python side only: nothing of them is compiled in.  lineanalog.compiled: the
# thread pool; cache_stamp: the stamp itself
PYTHON_SIDE = {"compiled.py", "cache_stamp.py"}


def test_every_module_compiled_into_bessel_ratio_is_stamped():
    """Its lineanalog imports (and theirs where they hold compiled code): all in COMPILED_IN, bar the Python-side
    ones, and nothing else there."""
    reached = compiled_in({"physics/bessel_ratio.py"}, PYTHON_SIDE)
    assert "physics/losses.py" in reached  # the walk sees the imports: it can find a module left out
    assert reached == set(bessel_ratio.COMPILED_IN)


def test_its_cached_functions_carry_the_stamp_of_those_files():
    assert bessel_ratio.STAMPED
    files = tuple(os.path.abspath(path) for path in
                  [bessel_ratio.__file__, *map(cache_stamp.package_file, bessel_ratio.COMPILED_IN)])
    assert all(os.path.isfile(path) for path in files)
    stamp = cache_stamp.files_stamp(tuple(os.path.normcase(path) for path in files))
    assert stamp is not None
    cached = [value for value in vars(bessel_ratio).values()
              if getattr(getattr(value, "_cache", None), "_impl", None) is not None]
    assert {f.py_func.__name__ for f in cached} >= {"_middle", "_factor_row", "_viscous_rows"}
    for function in cached:
        assert function._cache._impl.locator.get_source_stamp() == stamp, function.py_func.__name__


PROGRAM = textwrap.dedent("""
    import os, sys
    sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))
    import numba as nb
    import constant
    if os.environ.get("STAMPED") == "1":
        from lineanalog.cache_stamp import stamp_caches
        stamp_caches([__file__], [constant.__file__])
    @nb.njit(cache=True)
    def value():
        return constant.K
    print(value())
""")


def _run(folder, stamped: bool) -> str:
    root = os.path.dirname(os.path.dirname(os.path.abspath(cache_stamp.__file__)))  # this tree's lineanalog
    env = dict(os.environ, NUMBA_CACHE_DIR=str(folder / "cache"), STAMPED="1" if stamped else "0",
               PYTHONPATH=os.pathsep.join([root, *filter(None, [os.environ.get("PYTHONPATH")])]))
    env.pop("NUMBA_CACHE_LOCATOR_CLASSES", None)
    done = subprocess.run([sys.executable, str(folder / "program.py")], env=env, capture_output=True, text=True,
                          check=False)
    assert done.returncode == 0, done.stderr
    return done.stdout.strip()


@pytest.mark.parametrize("stamped", [False, True])
def test_an_edit_of_a_compiled_in_module_recompiles_only_with_the_stamp(tmp_path, stamped):
    """A cached function that freezes another module's constant, run in a fresh process before and after an edit of
    that module (its own file untouched): numba's stamp alone loads the stale value (which shows the test can
    tell), the stamp of both files recompiles."""
    folder = tmp_path / ("stamped" if stamped else "numba")
    folder.mkdir()
    (folder / "program.py").write_text(PROGRAM)
    (folder / "constant.py").write_text("K = 1\n")
    assert _run(folder, stamped) == "1"
    (folder / "constant.py").write_text("K = 2\n")
    assert _run(folder, stamped) == ("2" if stamped else "1")
