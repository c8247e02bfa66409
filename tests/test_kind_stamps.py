"""The stamps of the kinds of compiled solve (issue 24, the first run on a fresh install): a run that compiled a
kind, and has it in numba's cache, stamps that kind; the next command-line job of that kind takes the compiled path
without the cold route's notice, a job of another kind still takes the cold route; a stale stamp, a failed
compile and another target CPU make no kind built."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from lineanalog import compiled

numba = pytest.importorskip("numba")

ROOT = Path(__file__).resolve().parents[1]

STEPS_PER_SECOND = 1.0 / (30e-6 + 30e-9 * 371)
"""Steps of the uniform-matched tube (371 unknowns) per second of the Python step loop by the cost model of
``lineanalog.time.transient._compiled_steps`` (30 µs a step and 30 ns an unknown and step)."""

JOB = """
import sys
import lineanalog
from lineanalog import compiled
from lineanalog.time.transient import Ramp, simulate
from lineanalog.frequency import solver
from lineanalog.circuit.cells import build_circuit

compiled.announce_compilation(sys.stderr)
network = lineanalog.examples.load("uniform-matched")
steps = int(float(sys.argv[1]) * {steps_per_second})
result = simulate(network, Ramp(1e-6, rise_time=0.01), t_end=steps * 1e-5, dt=1e-5, stride=100)
print("compiled" if "lineanalog.time.stepping" in sys.modules else "numpy")
print(compiled.kernels_built("stepping"))
# a frequency-domain job of 0.6-8 s of numpy work by the cost model, of another kind: the cold route's choice
tree = lineanalog.examples.load("stergiopulos1992-55")
circuit = build_circuit(tree, float(tree.frequencies.max()))
seconds = solver._numpy_seconds(circuit, tree.frequencies.size, 4.0)
assert compiled.START_SECONDS < seconds <= compiled.COLD_SECONDS, seconds
print(solver._worth_compiling(circuit, tree.frequencies.size, 4.0))
""".replace("{steps_per_second}", repr(STEPS_PER_SECOND))


def _job(cache, python_seconds, cpu_name=None):
    environment = {key: value for key, value in os.environ.items() if not key.startswith("NUMBA_")}
    environment.update(NUMBA_CACHE_DIR=str(cache), PYTHONPATH=str(ROOT))
    if cpu_name:
        environment["NUMBA_CPU_NAME"] = cpu_name
    done = subprocess.run([sys.executable, "-W", "error", "-c", JOB, str(python_seconds)], cwd=ROOT,
                          env=environment, capture_output=True, text=True, timeout=1200)
    assert done.returncode == 0, done.stderr
    return done.stdout.split("\n")[:3], done.stderr


def test_a_run_that_compiled_a_kind_makes_the_next_job_of_that_kind_take_the_compiled_path(tmp_path):
    """End to end, the smallest kind (the transient's step loop, a compile of ~2 s of CPU), an empty
    ``NUMBA_CACHE_DIR``, the command line's notices on (``announce_compilation``).  A step job above the step
    loop's cold limit (``cold_seconds("time")``, 1.5 s of Python steps by the cost model) compiles, announced,
    and stamps its kind; a job below the limit then takes the compiled path with no notice, where on a cache
    without the stamp it takes the Python loop with the notice; a tree job of 0.6-8 s (another kind) still takes
    the cold route.  With ``NUMBA_CPU_NAME=generic`` (CI's round) numba compiles for another target, into other
    entries of the same cache: the host's stamp does not make the generic kernels built, and the other way round."""
    limit = compiled.cold_seconds("time")
    small, large = 0.6 * limit, 1.4 * limit
    assert compiled.START_SECONDS < small  # numba's start pays: the compiled path once built
    cache = tmp_path / "cache"
    before, notice = _job(cache, small)
    assert before == ["numpy", "False", "False"], before
    assert notice.count("not built for this machine yet") == 1 and "compiling" not in notice, notice
    first, announced = _job(cache, large)
    assert first == ["compiled", "True", "False"], first
    assert "compiling the numerical kernels" in announced, announced
    assert len(list(cache.glob("time_*/lineanalog-stepping-*-compiled-*.stamp"))) == 1
    after, quiet = _job(cache, small)
    assert after[:2] == ["compiled", "True"], after
    assert "compiling" not in quiet and quiet.count("not built for this machine yet") == 1, quiet  # the tree's
    assert after[2] == "False"  # the tree job: another kind, not built, so the cold route
    generic, said = _job(cache, small, cpu_name="generic")
    assert generic == ["numpy", "False", "False"] and "not built" in said, (generic, said)
    _job(cache, large, cpu_name="generic")
    assert len(list(cache.glob("time_*/lineanalog-stepping-*-compiled-*.stamp"))) == 2  # one per target
    again, quiet = _job(cache, small, cpu_name="generic")
    assert again[:2] == ["compiled", "True"] and "compiling" not in quiet, (again, quiet)


FAILED = """
import importlib.util, os, sys
import numba
from lineanalog import compiled

path = os.path.join(sys.argv[1], "probe_kernels.py")
with open(path, "w") as source:
    source.write("import numba\\n\\n@numba.njit(cache=True)\\ndef good(x):\\n    return x + 1\\n\\n"
                 "@numba.njit(cache=True)\\ndef bad(x):\\n    return x.no_such_attribute\\n")
spec = importlib.util.spec_from_file_location("lineanalog._probe_kernels", path)
module = importlib.util.module_from_spec(spec)
sys.modules[spec.name] = module
spec.loader.exec_module(module)
assert module.good(1) == 2
print(compiled._kernels_cached())
try:
    module.bad(1.0)
except numba.core.errors.TypingError:
    pass
print(compiled._kernels_cached())
print(compiled.kind_done("stepping"), compiled.kernels_built("stepping"))
"""


def test_a_failed_compile_writes_no_stamp(tmp_path):
    """A kernel of lineanalog that numba compiled and cached reads as cached; one whose compile failed (a cache
    miss with no entry in numba's index) makes every stamp wait: :func:`lineanalog.compiled.kind_done` writes
    none.  (A compile interrupted, or failing, inside a route never reaches its ``kind_done``.)"""
    environment = {key: value for key, value in os.environ.items() if not key.startswith("NUMBA_")}
    environment.update(NUMBA_CACHE_DIR=str(tmp_path / "cache"), PYTHONPATH=str(ROOT))
    done = subprocess.run([sys.executable, "-c", FAILED, str(tmp_path)], cwd=ROOT, env=environment,
                          capture_output=True, text=True, timeout=600)
    assert done.returncode == 0, done.stderr
    assert done.stdout.split("\n")[:3] == ["True", "False", "[] False"], done.stdout
    assert not list((tmp_path / "cache").rglob("*.stamp"))


@pytest.fixture
def stamps(tmp_path, monkeypatch):
    """An empty ``NUMBA_CACHE_DIR`` for the stamps, the step loop's and the frequency kernels' modules out of
    ``sys.modules`` (so their stamps decide), the keys and the kinds seen computed afresh."""
    monkeypatch.setenv("NUMBA_CACHE_DIR", str(tmp_path / "cache"))
    for family in ("time", "frequency"):  # a family's module imported counts as built (this process paid for it)
        monkeypatch.delitem(sys.modules, compiled.FAMILIES[family][0], raising=False)
    monkeypatch.setattr(compiled, "_KEYS", {})
    monkeypatch.setattr(compiled, "_DONE", set())
    monkeypatch.setattr(compiled, "_USED", set())
    return tmp_path


def test_a_stamp_is_written_only_where_the_kernels_are_in_numbas_cache(stamps, monkeypatch):
    """:func:`lineanalog.compiled.kind_done` stamps the kinds it is given and those noted by ``kind_used``, once
    each, and only where every kernel compiled is in numba's cache (``_kernels_cached``, replaced here); a stamp
    that cannot be written leaves the kind unstamped without an error."""
    cached = {"value": False}
    monkeypatch.setattr(compiled, "_kernels_cached", lambda family=None, folder=None: cached["value"])
    compiled.kind_used("stepping")
    assert compiled.kind_done() == [] and not compiled.kernels_built("stepping")
    monkeypatch.setattr(compiled, "_DONE", set())
    cached["value"] = True
    compiled.kind_used("stepping")
    written = compiled.kind_done("tree-input")
    assert len(written) == 2 and compiled.kernels_built("stepping", "tree-input")
    assert not compiled.kernels_built("tree")  # another kind: not built
    assert compiled.kind_done("stepping") == []  # once per process
    # a stamp that cannot be written (a folder numba reads but this process may not write: numba_cache_dir takes
    # the first writable one, as numba does, so a read-only folder is met only in a race): no stamp, no error
    def refuse(source, target):
        raise PermissionError(13, "Permission denied", target)

    monkeypatch.setattr(compiled.os, "replace", refuse)
    assert compiled.kind_done("tree") == [] and not compiled.kernels_built("tree")
    assert not list(Path(compiled._kind_folder("tree")).glob("*.part"))


def test_a_stale_stamp_is_not_trusted(stamps, monkeypatch):
    """The stamp is named after the contents of the family's files (and numba's, Python's and the processor's):
    after an edit of a kernel file the stamp written before reads as not built, and the next mark replaces it."""
    kernel = stamps / "stepping_copy.py"
    kernel.write_text("x = 1\n")
    module, folder, _ = compiled.FAMILIES["time"]
    monkeypatch.setitem(compiled.FAMILIES, "time", (module, folder, (str(kernel),)))  # joined to _ROOT: itself
    first = compiled.mark_built("stepping")
    assert compiled.kernels_built("stepping")
    kernel.write_text("x = 2\n")  # an edit, seen by the next process (keys and file hashes are per process)
    monkeypatch.setattr(compiled, "_KEYS", {})
    from lineanalog import cache_stamp

    cache_stamp.files_stamp.cache_clear()
    assert not compiled.kernels_built("stepping")
    second = compiled.mark_built("stepping")
    assert second != first and compiled.kernels_built("stepping")
    assert not Path(first).exists() and Path(second).exists()


def test_the_stamp_key_hashes_files_as_the_kernels_cache_stamp_does(stamps):
    """``_stamp_key``'s file part is :func:`lineanalog.cache_stamp.files_stamp` of the family's files and numba's and
    llvmlite's ``_version.py``: the same files give the same hash, so the two cannot drift apart."""
    import glob
    import hashlib
    import importlib.util
    import platform

    from lineanalog.cache_stamp import files_stamp

    files = [path for pattern in compiled.FAMILIES["time"][2]
             for path in sorted(glob.glob(os.path.join(compiled._ROOT, pattern)))]
    files += [os.path.join(os.path.dirname(importlib.util.find_spec(package).origin), "_version.py")
              for package in ("numba", "llvmlite")]
    target = "|".join(os.environ.get(name, "") for name in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES"))
    expected = hashlib.sha256(f"stepping|{sys.version}|{sys.implementation.cache_tag}|{platform.machine()}|{target}|"
                              f"{files_stamp(tuple(files))}|{compiled._processor()}".encode()).hexdigest()
    assert compiled._stamp_key("stepping") == expected
    assert compiled._stamp_key("stepping") != compiled._stamp_key("tree")


def test_every_kind_has_a_family_and_the_routes_name_known_kinds():
    """Each kind of :data:`lineanalog.compiled.KINDS` belongs to a family; the kinds the frequency-domain route
    predicts (``solve_kinds``) and the tree kernels' group kinds are among them; the route's block is the kernels'."""
    import lineanalog
    from lineanalog.circuit.cells import build_circuit
    from lineanalog.frequency import solver
    from lineanalog.frequency.compiled_tree import _group_kind
    from lineanalog.frequency.kernels import LANES

    assert solver.BLOCK == LANES
    assert all(family in compiled.FAMILIES for family, _ in compiled.KINDS.values())
    assert {kind for family in compiled.FAMILIES for kind in compiled.kinds_of(family)} == set(compiled.KINDS)
    groups = (_group_kind(True, None, None), _group_kind(False, [0], []), _group_kind(False, [0, 3], []))
    assert set(groups) == {"tree", "tree-input", "tree-sites"}
    assert {_group_kind(True, None, None, True), _group_kind(False, [0], [], True),
            _group_kind(False, [0, 3], [], True)} == {kind + "-affine" for kind in groups} <= set(compiled.KINDS)
    bifurcation = lineanalog.examples.load("bifurcation")  # lossless: an affine tree (TreePlan.affine)
    tabulated = lineanalog.examples.load("bifurcation-lumped-load")  # a lumped load's table inside a run
    womersley = lineanalog.examples.load("stergiopulos1992-55")
    plain = build_circuit(bifurcation, 20.0)
    loaded = build_circuit(tabulated, 20.0)
    lossy = build_circuit(womersley, 20.0)
    for circuit, nf, outputs, expected in (
            (plain, 81, "all", ("tree-affine",)), (plain, 81, "input", ("tree-input-affine",)),
            (plain, 81, ["root"], ("tree-sites-affine",)), (loaded, 81, "all", ("tree",)),
            (loaded, 81, "input", ("tree-input",)), (lossy, 81, "all", ("womersley-fused-tree",)),
            (lossy, 81, ["aortic-root"], ("womersley-fused-sites",)),
            (lossy, LANES, "all", ("tree", "womersley-cells")),
            (lossy, 81, "input", ("womersley-fused",)), (lossy, LANES, "input", ("tree-input", "womersley-cells"))):
        kinds = solver.solve_kinds(circuit, nf, outputs)
        assert kinds == expected and set(kinds) <= set(compiled.KINDS), (outputs, kinds)
    assert solver.solve_kinds(plain, 81, loops=True) == ("loops",)
