"""The command line says when numba compiles lineanalog's kernels (a cache miss), and nothing when it loads them."""

import io

import pytest

from lineanalog import compiled

numba = pytest.importorskip("numba")


def _function_of(module: str):
    """A fresh numba function whose module is ``module`` (as the kernels' is lineanalog's)."""
    namespace = {"__name__": module}
    exec("def probe(x):\n    return x + 1\n", namespace)
    return numba.njit(namespace["probe"])


def test_a_compile_of_a_lineanalog_kernel_is_announced_once_and_timed(monkeypatch):
    stream = io.StringIO()
    monkeypatch.setitem(compiled._ANNOUNCE, "started", None)
    monkeypatch.setitem(compiled._ANNOUNCE, "kernels", 0)
    monkeypatch.setitem(compiled._ANNOUNCE, "seconds", 0.0)
    monkeypatch.setitem(compiled._ANNOUNCE, "each", {})
    compiled.announce_compilation(stream)
    try:
        assert _function_of("lineanalog.probe_module")(1) == 2
        assert _function_of("lineanalog.other_probe")(1.5) == 2.5
        assert _function_of("lineanalog.other_probe")(1.5) == 2.5
        printed = stream.getvalue()
        assert printed.count("compiling the numerical kernels") == 1, printed
        assert compiled._ANNOUNCE["kernels"] == 3 and compiled._ANNOUNCE["seconds"] > 0
        compiled._report_compilation()
        assert "3 kernels compiled in" in stream.getvalue()
        assert "(probe " in stream.getvalue()  # the slowest named, with its seconds (all three are 'probe')
    finally:
        compiled._ANNOUNCE["stream"] = None


def test_each_kernel_is_timed_without_the_kernels_it_calls(monkeypatch):
    """numba compiles a kernel's callees inside the kernel's own compile: the notice gives each kernel its own time
    (it had given the outermost kernel everything below it: "_group_full 36 s"), and the own times add up to the
    total."""
    stream = io.StringIO()
    for key, value in (("started", None), ("kernels", 0), ("seconds", 0.0), ("each", {})):
        monkeypatch.setitem(compiled._ANNOUNCE, key, value)
    namespace = {"__name__": "lineanalog.probe_nested", "numba": numba}
    exec("@numba.njit\ndef inner(x):\n    return x * 2\n\n@numba.njit\ndef outer(x):\n    return inner(x) + 1\n",
         namespace)
    compiled.announce_compilation(stream)
    try:
        assert namespace["outer"](1) == 3
        each = compiled._ANNOUNCE["each"]
        assert compiled._ANNOUNCE["kernels"] == 2 and set(each) == {"inner", "outer"}
        assert 0 < each["inner"] and 0 < each["outer"] < compiled._ANNOUNCE["seconds"]
        # outer's own time is its whole time less inner's: the two add up to the whole, to the rounding of the
        # one subtraction and one addition of numbers below a minute (a few ulp; 1e-12 relative is far above)
        assert each["inner"] + each["outer"] == pytest.approx(compiled._ANNOUNCE["seconds"], rel=1e-12)
        compiled._report_compilation()
        assert "each kernel's own time, without the kernels it calls" in stream.getvalue()
    finally:
        compiled._ANNOUNCE["stream"] = None


def test_other_modules_compiles_are_not_announced(monkeypatch):
    stream = io.StringIO()
    monkeypatch.setitem(compiled._ANNOUNCE, "started", None)
    monkeypatch.setitem(compiled._ANNOUNCE, "kernels", 0)
    compiled.announce_compilation(stream)
    try:
        assert _function_of("someone_else")(1) == 2
        assert stream.getvalue() == "" and compiled._ANNOUNCE["kernels"] == 0
    finally:
        compiled._ANNOUNCE["stream"] = None
