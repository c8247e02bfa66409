"""The command line says when numba compiles lineanalog's kernels (a cache miss), and nothing when it loads them;
compiled_module gives None when numba is not installed and warns of any other failure to import a kernel module."""

import io
import re
import sys
from pathlib import Path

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


# --- which import failures mean "no numba" ------------------------------------------------------------------------
PROBE = "lineanalog_probe_kernels"
"""A package of stand-in kernel modules written for these tests, each failing to import in its own way."""


@pytest.fixture
def probes(tmp_path, monkeypatch):
    package = tmp_path / PROBE
    package.mkdir()
    (package / "__init__.py").write_text("")
    (package / "good.py").write_text("import numba\n\nVALUE = 1\n")
    (package / "renamed.py").write_text("from lineanalog.compiled import no_such_name  # a name renamed\n")
    (package / "needs_llvmlite.py").write_text("import llvmlite\n")
    (package / "numba_submodule.py").write_text("import numba.no_such_submodule  # an older or newer numba\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    monkeypatch.setattr(compiled, "_BROKEN", set())
    monkeypatch.delenv("LINEANALOG_NO_NUMBA", raising=False)
    yield f"{PROBE}."
    for name in [name for name in sys.modules if name.split(".")[0] == PROBE]:
        del sys.modules[name]


def test_a_kernel_module_is_given_when_numba_imports(probes):
    assert compiled.compiled_module(probes + "good", float("inf")).VALUE == 1


def test_numba_or_llvmlite_not_installed_gives_none_quietly(probes, monkeypatch):
    # the suite's "error" filter: a warning here would fail the test
    monkeypatch.setitem(sys.modules, "llvmlite", None)  # `import llvmlite` fails as if it were not installed
    assert compiled.compiled_module(probes + "needs_llvmlite", float("inf")) is None
    assert compiled.compiled_module(probes + "good", float("inf")) is not None
    monkeypatch.setitem(sys.modules, "numba", None)  # numba not found, even by a module already imported
    for name in (probes + "good", "lineanalog.frequency.kernels", "lineanalog.physics.bessel_ratio"):
        assert compiled.compiled_module(name, float("inf")) is None, name
    assert compiled._BROKEN == set()


@pytest.mark.parametrize("module, cause", [
    ("renamed", r"ImportError: cannot import name 'no_such_name' from 'lineanalog\.compiled'"),
    ("numba_submodule", r"ModuleNotFoundError: No module named 'numba\.no_such_submodule'")])
def test_an_import_error_inside_a_kernel_module_is_not_hidden(probes, module, cause):
    with pytest.warns(compiled.CompiledCodeWarning) as caught:
        assert compiled.compiled_module(probes + module, float("inf")) is None
    assert len(caught) == 1
    text = str(caught[0].message)
    assert re.search(rf"the compiled module {probes}{module} could not be imported .*\({cause}", text), text
    assert "numpy/SciPy path is used instead" in text and "LINEANALOG_NO_NUMBA=1" in text
    assert caught[0].filename == __file__  # stacklevel: the caller that asked for the module
    # once: not imported again, and no second warning (the suite's "error" filter would raise it)
    assert compiled.compiled_module(probes + module, float("inf")) is None


# --- a cold cache: where numba keeps the kernels, and what a job does before they are compiled ----------------------
ROOT = Path(__file__).resolve().parents[1]

LOCATIONS = """
import importlib, os, sys
import numba
from lineanalog import compiled
for family, (module, folder, _) in compiled.FAMILIES.items():
    namespace = vars(importlib.import_module(module))
    paths = {value._cache.cache_path for value in namespace.values()
             if isinstance(value, numba.core.dispatcher.Dispatcher) and value._cache.cache_path is not None}
    assert paths, family
    print(family, *sorted(paths), compiled.numba_cache_dir(os.path.join(compiled._ROOT, *folder.split("/"))),
          sep="\t")
"""


def _locations(environment, cwd, package_root=ROOT):
    import subprocess

    environment = dict(environment, PYTHONPATH=str(package_root))
    done = subprocess.run([sys.executable, "-c", LOCATIONS], cwd=cwd, env=environment, capture_output=True,
                          text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    lines = [line.split("\t") for line in done.stdout.splitlines()]
    assert [line[0] for line in lines] == list(compiled.FAMILIES), done.stdout
    return {line[0]: line[1:] for line in lines}


def test_the_cache_folder_is_found_where_numba_puts_it(tmp_path):
    """numba's own locator (the folder each cached kernel's dispatcher reads and writes) against
    :func:`lineanalog.compiled.numba_cache_dir`, which imports no numba: with ``NUMBA_CACHE_DIR``; without it,
    beside the package's files (``__pycache__``); and for a package its user cannot write (an installed
    site-packages), with a ``NUMBA_CACHE_DIR`` it cannot write either, in the user-wide folder.  Imports the kernels
    only: nothing is compiled."""
    import os
    import shutil

    environment = {key: value for key, value in os.environ.items() if not key.startswith("NUMBA_")}
    cache = tmp_path / "numba cache"
    found = _locations(dict(environment, NUMBA_CACHE_DIR=str(cache)), tmp_path)
    for family, (numba_path, ours) in found.items():
        assert numba_path == ours and ours.startswith(str(cache) + os.sep), (family, numba_path, ours)
    for family, (numba_path, ours) in _locations(environment, tmp_path).items():
        assert numba_path == ours and ours.endswith(os.sep + "__pycache__"), (family, numba_path, ours)
    # a package its user cannot write: a copy (without caches) whose folders are read-only, or, for root, who may
    # write any folder whatever its mode, whose cache folders cannot be made (a file of that name is in the way:
    # numba's makedirs fails as on a read-only folder); and a NUMBA_CACHE_DIR that cannot be made either
    root = tmp_path / "installed"
    shutil.copytree(ROOT / "lineanalog", root / "site" / "lineanalog",
                    ignore=shutil.ignore_patterns("__pycache__", "*.nbi", "*.nbc"))
    (root / "home").mkdir()
    (root / "a file").write_text("")
    try:
        for folder, _, _ in os.walk(root / "site"):
            if os.geteuid() == 0:
                (Path(folder) / "__pycache__").write_text("")
            else:
                os.chmod(folder, 0o555)
        child = dict(environment, HOME=str(root / "home"), XDG_CACHE_HOME=str(root / "home" / "cache"),
                     NUMBA_CACHE_DIR=str(root / "a file" / "numba"))
        found = _locations(child, root / "home", package_root=root / "site")
        for family, (numba_path, ours) in found.items():
            assert numba_path == ours, (family, numba_path, ours)
            assert ours.startswith(str(root / "home" / "cache" / "numba") + os.sep), (family, ours)
    finally:
        for folder, _, _ in os.walk(root / "site"):
            os.chmod(folder, 0o755)


COLD = """
import sys
from lineanalog import compiled
compiled.announce_compilation(sys.stderr)
print(*(compiled.kernels_built(*compiled.kinds_of(family)) for family in compiled.FAMILIES))
print(compiled.compiled_module("lineanalog.time.stepping", 1.0),
      compiled.compiled_module("lineanalog.physics.bessel_ratio", 2.0, kind="womersley-cells"))
print("numba" in sys.modules)
print(compiled.compiled_module("lineanalog.time.stepping", 2 * compiled.COLD_SECONDS) is not None)
print(compiled.kernels_built("stepping"), compiled.kernels_built("tree"))
"""


def test_a_cold_cache_leaves_small_jobs_on_the_numpy_path_with_one_notice(tmp_path):
    """An empty ``NUMBA_CACHE_DIR``: no kind built; a compiled module asked for by a job the Python path does
    within COLD_SECONDS is not given (and numba not imported), with one notice for the two asks; a larger job's is,
    and its kinds are then built for this process (its family's module is loaded).  No kernel is compiled here."""
    import os
    import subprocess

    environment = {key: value for key, value in os.environ.items() if not key.startswith("NUMBA_")}
    environment["NUMBA_CACHE_DIR"] = str(tmp_path / "empty")
    done = subprocess.run([sys.executable, "-c", COLD], cwd=ROOT, env=environment, capture_output=True, text=True,
                          timeout=600)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split("\n")[:5] == ["False False False", "None None", "False", "True", "True False"], done.stdout
    assert done.stderr.count("lineanalog compile") == 1, done.stderr


def test_a_stamp_is_named_by_what_the_kernels_depend_on(tmp_path, monkeypatch):
    """:func:`lineanalog.compiled.mark_built` writes the stamp :func:`~lineanalog.compiled.kernels_built` looks for;
    another key (an edited kernel, another numba or processor) does not read as built and is removed by the next
    mark."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path))
    monkeypatch.delitem(sys.modules, "lineanalog.time.stepping", raising=False)
    monkeypatch.setattr(compiled, "_KEYS", {"stepping": "a" * 64})
    assert not compiled.kernels_built("stepping")
    first = compiled.mark_built("stepping")
    assert compiled.kernels_built("stepping") and Path(first).parent.parent == tmp_path
    monkeypatch.setattr(compiled, "_KEYS", {"stepping": "b" * 64})
    assert not compiled.kernels_built("stepping")
    second = compiled.mark_built("stepping")
    assert compiled.kernels_built("stepping") and not Path(first).exists() and Path(second).exists()


def test_a_family_stamp_hashes_every_file_of_the_kernels_cache_stamp():
    """The frequency family's stamp reads at least the files the kernels' own cache stamp hashes
    (``compilation.stamped_files``), so that no edit that recompiles the kernels leaves the family marked built;
    and each family's folder is the one its module's files are in."""
    import glob
    import importlib
    import os

    from lineanalog.frequency.kernels import compilation

    ours = {os.path.abspath(path) for pattern in compiled.FAMILIES["frequency"][2]
            for path in glob.glob(os.path.join(compiled._ROOT, pattern))}
    assert {os.path.abspath(path) for path in compilation.stamped_files()} <= ours
    for family, (module, folder, _) in compiled.FAMILIES.items():
        path = importlib.import_module(module).__file__
        assert os.path.dirname(os.path.abspath(path)) == os.path.join(compiled._ROOT, *folder.split("/")), family
        assert compiled.family_of(module) == family


def test_a_womersley_tree_needs_the_womersley_kinds_too():
    """The tree path's cold check asks for φ's kernels only where the circuit has Womersley cells: φ summed into
    the table for one block of frequencies, the fused every-node kernel (φ per block) for more."""
    import lineanalog
    from lineanalog.circuit.cells import build_circuit
    from lineanalog.frequency.solver import BLOCK, solve_kinds

    for name, count, expected in (("stergiopulos1992-55", None, ("womersley-fused-tree",)),
                                  ("stergiopulos1992-55", BLOCK, ("tree", "womersley-cells")),
                                  ("bifurcation", None, ("tree-affine",))):
        network = lineanalog.examples.load(name)
        circuit = build_circuit(network, float(network.frequencies.max()))
        assert network.frequencies.size > BLOCK
        assert solve_kinds(circuit, count or network.frequencies.size) == expected, name


def test_another_target_processor_is_another_key(monkeypatch):
    """numba keys its cache entries by the target CPU, which ``NUMBA_CPU_NAME`` replaces (CI's generic-CPU round):
    the kernels compiled for the host do not make those for ``generic`` built."""
    monkeypatch.setattr(compiled, "_KEYS", {})
    monkeypatch.delenv("NUMBA_CPU_NAME", raising=False)
    host, host_tag = compiled._stamp_key("stepping"), compiled._target_tag()
    monkeypatch.setattr(compiled, "_KEYS", {})
    monkeypatch.setenv("NUMBA_CPU_NAME", "generic")
    assert compiled._stamp_key("stepping") != host
    assert compiled._target_tag() != host_tag  # a stamp of one target does not remove the other's
