"""Where the compiled (numba) code is loaded from, and the threads it runs on.

The lowest layer of lineanalog beside :mod:`lineanalog.errors`: every layer that has a compiled form of a loop
(:mod:`lineanalog.physics.bessel_ratio`, :mod:`lineanalog.frequency.kernels`, :mod:`lineanalog.time.stepping`)
asks this module whether to use it, so none of them imports a higher layer to find out.  Imports nothing of
lineanalog but :mod:`lineanalog.cache_stamp` (its file hash, in the stamps' keys) and nothing compiled itself:
numba is imported only by the compiled modules, on first use.  It also tells, without numba, whether the kernels
of a kind of solve are compiled for this machine yet (:func:`kernels_built`, :data:`KINDS`), sends small jobs to the
numpy paths until they are (:data:`COLD_SECONDS`), and stamps a kind built once a run has compiled it into numba's
cache (:func:`kind_done`).
"""

from __future__ import annotations

import contextlib
import importlib
import importlib.util
import os
import sys
import threading
import warnings

__all__ = ["numba_allowed", "compiled_module", "thread_pool", "announce_compilation", "START_SECONDS",
           "COLD_SECONDS", "CompiledCodeWarning", "FAMILIES", "family_of", "numba_cache_dir", "kernels_built",
           "mark_built", "cold_route", "cold_notice", "cold_seconds", "KINDS", "kinds_of", "kind_used",
           "kind_done"]

START_SECONDS = 0.6
"""CPU seconds a process pays to start using the compiled kernels, numba's cache warm: importing numba and the
kernels' modules (~0.2–0.3 s), numba setting up its CPU target on the first kernel it loads (its
``BaseContext.refresh``: the implementation registries, and ``scipy.linalg`` for its BLAS, ~0.3 s) and loading the
few kernels of a solve from the cache (~0.01–0.05 s each).  Measured on the project's 2-core machine: 0.50–0.76 s
at load 5 for the first compiled solve of the bifurcation less its second (``benchmarks/startup_speed.py``'s
``numba`` and ``cached`` rows together), and ``lineanalog run --no-plots`` end to end with and without
``LINEANALOG_NO_NUMBA`` on the circle of Willis, fig5-tube and matthys2007-37 put it at 0.7–0.85 s there
(benchmarks/README.md, "numba's fixed start"); the cost models of the numpy paths are idle-machine figures, so
the idle figure, ~0.6 s, is what they are weighed against.  The first value written here, 0.3 s, counted the
import and the cached loads but not the target set-up, and sent jobs of 0.3–0.6 s to the compiled path, which then
cost them more than the numpy path would have."""


def numba_allowed() -> bool:
    """False when ``LINEANALOG_NO_NUMBA`` is set (to anything but 0, false, no): the numpy/SciPy paths are used."""
    return os.environ.get("LINEANALOG_NO_NUMBA", "").strip().lower() in ("", "0", "false", "no")


class CompiledCodeWarning(UserWarning):
    """A compiled module of lineanalog that numba is installed for but that could not be imported (numba and
    llvmlite of mismatched versions, a broken install, a bug in the module): the numpy/SciPy path is used instead."""


_BROKEN: set = set()
"""The compiled modules that failed to import with numba installed, warned about once: not tried again."""


def compiled_module(name: str, python_seconds: float, kind: str | None = None):
    """The compiled module ``name`` (dotted, e.g. ``"lineanalog.physics.bessel_ratio"``) when numba may be used
    and it pays.

    It pays always once numba is loaded, otherwise when the Python path would take more than
    :data:`START_SECONDS` (numba's import, its target set-up and the cached kernels' loads), so that a small run
    never pays for it; and on a cold cache (:func:`kernels_built` false for the caller's kind) only when it
    would take more than :func:`cold_seconds` (:data:`COLD_SECONDS`, less for a family that compiles faster), so
    that a small run does not wait for numba to compile the kernels (:func:`cold_notice` says so once).  ``kind``:
    the kind of compiled solve (:data:`KINDS`) the caller runs with it, whose stamp decides; None: every kind of the
    module's family (built only once all are).  The caller calls :func:`kind_done` once its compiled work is done.
    None when it does not pay, when numba is not installed (nor llvmlite, which it needs) or when
    ``LINEANALOG_NO_NUMBA`` is set.  Any other failure to import it is not "no numba" (a numba and llvmlite of
    mismatched versions, a name renamed inside lineanalog): it warns once with a :class:`CompiledCodeWarning`
    naming the module and the cause, and gives None, so that the numpy/SciPy path, which computes the same, serves.
    A warning rather than an error: the results do not depend on it, only the speed does, and LINEANALOG_NO_NUMBA=1
    is the user's way to silence it; the test suite's ``error`` filter makes it an error there.
    """
    if not numba_allowed() or ("numba" not in sys.modules and python_seconds <= START_SECONDS):
        return None
    family = family_of(name)
    if "numba" not in sys.modules and family is not None and python_seconds <= cold_seconds(family):
        if cold_route() and not kernels_built(*((kind,) if kind else kinds_of(family))):
            cold_notice(python_seconds)
            return None
    if name in _BROKEN or not _installed("numba"):
        return None
    try:
        if _ANNOUNCE["stream"] is not None:
            _listen_for_compilation()
        return importlib.import_module(name)
    except ImportError as error:
        if _numba_missing(error):
            return None
        cause = " ".join(f"{type(error).__name__}: {error}".split())
        warnings.warn(f"the compiled module {name} could not be imported although numba is installed "
                      f"({cause}); the numpy/SciPy path is used instead, with the same results more slowly.  numba "
                      "and llvmlite of mismatched versions are the usual cause (pip install --upgrade numba "
                      "installs a matching pair); LINEANALOG_NO_NUMBA=1 uses the numpy paths without trying numba",
                      CompiledCodeWarning, stacklevel=2)
        _BROKEN.add(name)  # after the warning: one the filters make an error is raised again at the next call
        return None


def _installed(package: str) -> bool:
    """Whether the top-level ``package`` can be found, without importing it."""
    try:
        return importlib.util.find_spec(package) is not None
    except (ImportError, ValueError):  # a module in sys.modules without a spec, or a broken finder
        return False


def _numba_missing(error: ImportError) -> bool:
    """Whether ``error`` says numba or llvmlite is not installed: a module of theirs not found, and their package
    not found either.  A module missing from an installed numba is a version mismatch, not "no numba"."""
    missing = getattr(error, "name", None) if isinstance(error, ModuleNotFoundError) else None
    package = (missing or "").partition(".")[0]
    return package in ("numba", "llvmlite") and not _installed(package)


# --- a cold cache: which kernels are compiled, and what a small job does meanwhile ------------------------------
COLD_SECONDS = 8.0
"""CPU seconds of the numpy path up to which a job takes it while the kernels it needs are not yet compiled for
this machine (:func:`kernels_built`), rather than waiting for numba to compile them.  A cold compile of the
kernels of one solve costs 22–28 s of CPU time (``lineanalog run`` adan56 and stergiopulos1992-55 with an empty
cache at load ~3: benchmarks/README.md, "The first run on a fresh install"), and the numpy paths' cost models are
idle-machine figures that a loaded machine doubles or more (adan56's run, 5.4 s by the model, took 8.7 s of CPU
time there): a job the model puts below 8 s still finishes on the numpy path before the compile alone would, and
that covers the default run (estimate included) of every bundled network.  Larger jobs compile, announced.  Also
below the 10 s that the batch path passes where it has no numpy path (``lineanalog.study.batch``)."""

FAMILY_COMPILE_SECONDS = {"frequency": 25.0, "bessel": 7.0, "time": 1.5}
"""CPU seconds numba takes to compile what one job needs of each family (:data:`FAMILIES`) on a cold cache, at
load ~5: the tree kernels of one solve 22–28 s (``lineanalog run`` adan56, stergiopulos1992-55 with an empty
cache), Womersley's φ 7.1–8.2 s, the transient's step loop 1.5–1.9 s (``lineanalog compile``'s steps:
benchmarks/README.md, "The first run on a fresh install")."""


def cold_seconds(family: str) -> float:
    """The Python path's CPU seconds up to which a job of ``family`` takes it on a cold cache: :data:`COLD_SECONDS`,
    or less where the family compiles faster than that (the transient's step loop: compiling it costs less than
    the Python steps it replaces beyond 1.5 s)."""
    return min(COLD_SECONDS, FAMILY_COMPILE_SECONDS[family])


_ROOT = os.path.dirname(os.path.abspath(__file__))

FAMILIES = {
    "frequency": ("lineanalog.frequency.kernels", "frequency/kernels",
                  ("frequency/kernels/*.py", "physics/bessel_ratio.py", "physics/losses.py",
                   "physics/womersley_table.py")),
    "bessel": ("lineanalog.physics.bessel_ratio", "physics",
               ("physics/bessel_ratio.py", "physics/losses.py", "physics/womersley_table.py")),
    "time": ("lineanalog.time.stepping", "time", ("time/stepping.py",)),
}
"""The compiled modules, by family: (the module, the folder of ``lineanalog/`` whose files define its kernels and so
where numba caches them, and the files their compiled code depends on, relative to ``lineanalog/``).
``frequency``: the tree, loop, Womersley, residual, flow-sample, Windkessel and batch kernels
(:mod:`lineanalog.frequency.kernels`; the files are those of its cache stamp,
``lineanalog.frequency.kernels.compilation.stamped_files``, as a test checks); ``bessel``: Womersley's φ
(:mod:`lineanalog.physics.bessel_ratio`, which reads its constants from the other two); ``time``: the transient's
step loop (:mod:`lineanalog.time.stepping`)."""


KINDS = {
    "tree": ("frequency", "the tree kernels with every node asked for (_group_full: its sweep, back substitution and "
                          "run functions), the flow samples and the backward error"),
    "tree-sites": ("frequency", "the tree kernels at chosen sites (_group_sites, _back_sites)"),
    "tree-input": ("frequency", "the tree kernels for the input impedance only (_group_input)"),
    "tree-affine": ("frequency", "the tree kernels with every node asked for, in their form for an affine tree "
                                 "(lineanalog.frequency.compiled_tree.TreePlan.affine: xz None, no tabulated steps)"),
    "tree-sites-affine": ("frequency", "the tree kernels at chosen sites, in their form for an affine tree"),
    "tree-input-affine": ("frequency", "the tree kernels for the input impedance only, in their form for an affine "
                                       "tree"),
    "womersley-fused": ("frequency", "the fused input-only kernel of Womersley trees "
                                     "(lineanalog.frequency.kernels.womersley, with φ's rows compiled in)"),
    "womersley-fused-tree": ("frequency", "the fused every-node kernel of Womersley trees (_group_full_womersley: "
                                          "φ per block, the sweep, back substitution and backward error with the "
                                          "summed corrections)"),
    "womersley-fused-sites": ("frequency", "the fused kernel of Womersley trees at chosen sites "
                                           "(_group_sites_womersley, _back_sites with the summed corrections)"),
    "loops": ("frequency", "the loop solver's kernel (lineanalog.frequency.kernels.loops)"),
    "batch": ("frequency", "the batch of networks' kernels (lineanalog.frequency.kernels.batch)"),
    "womersley-cells": ("bessel", "φ summed into the cells' series impedances (bessel_ratio.add_viscous_corrections)"),
    "womersley-ratio": ("bessel", "Womersley's φ at chosen α (bessel_ratio.womersley_middle)"),
    "stepping": ("time", "the transient's step loop (lineanalog.time.stepping)"),
}
"""The kinds of compiled solve, each with a stamp of its own (:func:`kernels_built`): kind → (its family of
:data:`FAMILIES`, what numba compiles for it).  numba compiles a kernel per signature on its first call, and what a
route calls is fixed by what it is asked for — every node, chosen sites or the input impedance (one thread-group kernel
each, ``kernels.GROUPS``, with the back substitution it needs), the loop kernel, the batch's, the step loop — and by the
cells: a Womersley tree's corrections are φ summed per cell by ``bessel_ratio`` (the tabulated path: the same tree
kernels as a lossless tree, plus ``womersley-cells``) or, for a solve of more than one block of frequencies, formed
inside the fused kernels (input impedance, every node, chosen sites).  So a kind is one of these, and a run that
compiled and cached it makes it built and no other.  The code that calls a kind's kernels says so (:func:`kind_used`),
the route that ran them says when it is done (:func:`kind_done`, which writes the stamps) and names the kinds it will
need before it compiles (``lineanalog.frequency.solver.solve_kinds``; the batch's, φ's and the step loop's callers of
:func:`compiled_module`); ``lineanalog compile`` runs every kind and marks them all.  A new specialisation is one entry
here, the :func:`kind_used` where its kernel is called and the line of ``solve_kinds`` that predicts it.  What a kind
does not tell apart (one block of frequencies over more than ``kernels.SPLIT_POSITIONS`` positions, which splits it over
two threads) is compiled, announced, by the first run that needs it."""


def kinds_of(family: str) -> tuple:
    """The kinds of :data:`KINDS` in ``family``."""
    return tuple(kind for kind, (owner, _) in KINDS.items() if owner == family)


def family_of(module: str) -> str | None:
    """The family of :data:`FAMILIES` the compiled module ``module`` (dotted) belongs to, or None."""
    for family, (name, _, _) in FAMILIES.items():
        if module == name or module.startswith(name + "."):
            return family
    return None


def numba_cache_dir(folder: str) -> str | None:
    """The folder numba caches the functions of the Python files in ``folder`` in, found as numba 0.5x–0.6x's
    locators do (``numba.core.caching``), in their order, without importing numba: ``NUMBA_CACHE_DIR``, then the
    ``__pycache__`` beside the files, then the user-wide cache (``$XDG_CACHE_HOME/numba`` or ``~/.cache/numba``
    on Linux, ``~/Library/Caches/numba`` on macOS, ``%LOCALAPPDATA%\\numba\\Cache`` on Windows), each taken where
    it can be made and written.  An installed package in a site-packages its user cannot write is so cached in the
    user-wide folder.  Under NUMBA_CACHE_DIR and the user-wide folder numba names the subfolder after the folder's
    name and the SHA-1 of its absolute path.  None where numba is told otherwise (``NUMBA_CACHE_LOCATOR_CLASSES``, or
    a ``.numba_config.yaml`` in the current folder) or none is writable."""
    if os.environ.get("NUMBA_CACHE_LOCATOR_CLASSES") or os.path.isfile(".numba_config.yaml"):
        return None
    import hashlib

    folder = os.path.abspath(folder)
    subfolder = os.path.basename(folder) + "_" + hashlib.sha1(folder.encode()).hexdigest()
    candidates = [os.path.join(os.environ["NUMBA_CACHE_DIR"], subfolder)] if os.environ.get("NUMBA_CACHE_DIR") else []
    candidates += [os.path.join(folder, "__pycache__"), os.path.join(_user_cache_dir(), subfolder)]
    return next((path for path in candidates if _writable(path)), None)


def _user_cache_dir() -> str:
    """numba's user-wide cache folder (its copy of ``appdirs.user_cache_dir("numba", appauthor=False)``)."""
    if sys.platform == "win32":
        return os.path.join(os.environ.get("LOCALAPPDATA", os.path.expanduser("~")), "numba", "Cache")
    if sys.platform == "darwin":
        return os.path.join(os.path.expanduser("~/Library/Caches"), "numba")
    return os.path.join(os.getenv("XDG_CACHE_HOME", os.path.expanduser("~/.cache")), "numba")


def _writable(path: str) -> bool:
    """Whether ``path`` is a folder that can be written, or can be made: numba tries to make it and write a file in
    it; here its nearest existing ancestor is asked, and nothing is made."""
    while not os.path.exists(path):
        parent = os.path.dirname(path)
        if parent == path:
            return False
        path = parent
    return os.path.isdir(path) and os.access(path, os.W_OK | os.X_OK)


_KEYS: dict = {}


def _stamp_key(kind: str) -> str | None:
    """What a kind's compiled kernels in numba's cache depend on, hashed: the kind, its family's files' contents
    (:data:`FAMILIES`) and numba's and llvmlite's versions (their ``_version.py``), hashed as the kernels' own cache
    stamp hashes files (:func:`lineanalog.cache_stamp.files_stamp`), the Python version and the processor (its model
    and feature flags, and ``NUMBA_CPU_NAME`` / ``NUMBA_CPU_FEATURES``, which replace them: numba keys each entry by
    the target CPU, so CI's round with ``NUMBA_CPU_NAME=generic`` has stamps of its own).  None where a file cannot
    be read (a zip import)."""
    if kind in _KEYS:
        return _KEYS[kind]
    import glob
    import hashlib
    import platform

    from lineanalog.cache_stamp import files_stamp

    family = KINDS[kind][0]
    files = [path for pattern in FAMILIES[family][2] for path in sorted(glob.glob(os.path.join(_ROOT, pattern)))]
    for package in ("numba", "llvmlite"):
        spec = importlib.util.find_spec(package)
        if spec is not None and spec.origin:
            files.append(os.path.join(os.path.dirname(spec.origin), "_version.py"))
    contents = files_stamp(tuple(files))
    if contents is None:
        _KEYS[kind] = None
        return None
    digest = hashlib.sha256(f"{kind}|{sys.version}|{sys.implementation.cache_tag}|{platform.machine()}|{_target()}|"
                            f"{contents}|{_processor()}".encode())
    _KEYS[kind] = digest.hexdigest()
    return _KEYS[kind]


def _target() -> str:
    """What numba compiles for: ``NUMBA_CPU_NAME`` and ``NUMBA_CPU_FEATURES`` (empty: the host's processor)."""
    return "|".join(os.environ.get(name, "") for name in ("NUMBA_CPU_NAME", "NUMBA_CPU_FEATURES"))


def _target_tag() -> str:
    """A short name of the target (:func:`_target` and the processor) in the stamp's file name: numba keeps the
    entries of every target side by side in one cache (CI's round with ``NUMBA_CPU_NAME=generic`` beside the
    host's), so a stamp replaces only the stamps of its own kind and target."""
    import hashlib

    return hashlib.sha256(f"{_target()}|{_processor()}".encode()).hexdigest()[:8]


def _processor() -> str:
    """The processor's model and feature flags (Linux: ``/proc/cpuinfo``'s first), else what platform knows."""
    import platform

    try:
        with open("/proc/cpuinfo", encoding="utf-8", errors="replace") as info:
            lines = [line for line in info.read().split("\n\n")[0].splitlines()
                     if line.split(":")[0].strip() in ("vendor_id", "model name", "flags", "Features", "CPU part")]
        return "\n".join(lines)
    except OSError:
        return f"{platform.processor()}|{platform.machine()}"


def _kind_folder(kind: str) -> str | None:
    """numba's cache folder of the kernels of ``kind``'s family (:func:`numba_cache_dir`)."""
    return numba_cache_dir(os.path.join(_ROOT, *FAMILIES[KINDS[kind][0]][1].split("/")))


def _stamp_path(kind: str) -> str | None:
    """The stamp file of ``kind`` in numba's cache folder of its family's kernels, or None where that is unknown."""
    folder = _kind_folder(kind)
    key = _stamp_key(kind) if folder is not None else None
    if key is None:
        return None
    return os.path.join(folder, f"lineanalog-{kind}-{_target_tag()}-compiled-{key[:32]}.stamp")


def kernels_built(*kinds: str) -> bool:
    """Whether the compiled kernels of each of ``kinds`` (:data:`KINDS`) are in numba's cache for this machine, so
    that using them costs a cached start (:data:`START_SECONDS`), not a compile of seconds to tens of seconds.

    True for a kind whose family's module this process has imported already (it has paid for the start), and for
    one whose stamp file is in numba's cache folder of its family's kernels (:func:`numba_cache_dir`): written
    there once every kernel the kind needs was compiled, or loaded, and is in numba's cache — by ``lineanalog
    compile`` for every kind, and by any run of that kind (:func:`kind_done`) — and named after the hash of what
    the kernels depend on (:func:`_stamp_key`: the family's files, numba's version, Python's, the processor), so
    that an upgrade of either, an edit of a kernel, another machine sharing the folder or an emptied cache (the
    stamp goes with it) reads as not built.  Also True where numba's cache folder cannot be told
    (:func:`numba_cache_dir` None) or the files cannot be read: nothing changes there.  Imports nothing: a few file
    reads and one stat."""
    for kind in kinds:
        if FAMILIES[KINDS[kind][0]][0] in sys.modules:
            continue
        path = _stamp_path(kind)
        if path is not None and not os.path.exists(path):
            return False
    return True


def mark_built(kind: str) -> str | None:
    """Write ``kind``'s stamp (:func:`kernels_built`), once all of its kernels are compiled and cached; returns its
    path (None where numba's cache folder is unknown).  Stamps of other keys of the kind and target are removed
    (an edited kernel's, another numba's).  The file is
    written whole, under another name, and renamed into place: a process that reads it meanwhile, or writes it at
    the same time, sees it whole or not at all."""
    path = _stamp_path(kind)
    if path is None:
        return None
    import glob

    folder = os.path.dirname(path)
    os.makedirs(folder, exist_ok=True)
    for old in glob.glob(os.path.join(folder, f"lineanalog-{kind}-{_target_tag()}-compiled-*.stamp")):
        if old != path:
            with contextlib.suppress(OSError):
                os.remove(old)
    part = f"{path}.{os.getpid()}.{threading.get_ident()}.part"
    try:
        with open(part, "w", encoding="utf-8") as stamp:
            stamp.write(f"{_stamp_key(kind)}\n")
        os.replace(part, path)
    finally:
        with contextlib.suppress(OSError):
            os.remove(part)
    return path


_DONE: set = set()
"""The kinds :func:`kind_done` has stamped, or tried to, in this process: each at most once."""

_USED: set = set()
"""The kinds whose kernels this process has called (:func:`kind_used`) and :func:`kind_done` has not seen yet."""


def kind_used(kind: str) -> None:
    """Note that the kernels of ``kind`` (:data:`KINDS`) were called and returned: their compiled code exists
    in this process.  Stamped by the next :func:`kind_done`, once the solve they are part of is done."""
    if kind not in _DONE:
        _USED.add(kind)


def kind_done(*kinds: str) -> list:
    """Say that a compiled solve has run to its end in this process: the kinds it used (``kinds`` and those noted
    by :func:`kind_used` since) had their kernels compiled, or loaded, without an error.  Writes the stamp of each
    (:func:`mark_built`) that is not there yet, if every kernel this process has compiled is in numba's cache for
    this machine (:func:`_kernels_cached`): so the next command-line job of that kind takes the compiled path
    rather than the cold route, as after ``lineanalog compile``.  A compile that failed or was interrupted never
    gets here; a cache folder numba could not write, or another than the stamp's, leaves the kernels out of it and so
    no stamp; a stamp that cannot be written (a read-only folder) is left out without an error.  The stamps
    written, by path.  Once per kind and process: later calls cost a set look-up."""
    pending = [kind for kind in (*kinds, *list(_USED)) if kind not in _DONE]
    _USED.clear()
    if not pending or "numba" not in sys.modules:
        return []
    written = []
    for kind in dict.fromkeys(pending):
        _DONE.add(kind)
        path = _stamp_path(kind)
        if path is None or os.path.exists(path) or not _kernels_cached(KINDS[kind][0], os.path.dirname(path)):
            continue
        with contextlib.suppress(OSError):  # a folder this process may read but not write: the stamp is a shortcut
            written.append(mark_built(kind))
    return written


def _kernels_cached(family: str | None = None, folder: str | None = None) -> bool:
    """Whether every kernel of lineanalog this process compiled (numba's cache misses: the loaded ones are in the
    cache) has its entry in numba's on-disk index for this machine — the index numba keys by the signature, the
    target CPU (``NUMBA_CPU_NAME`` …) and the function's code, and reads only while the source stamp matches —
    with its data file; and, with ``family``, the kernels of ``family`` are cached in ``folder``, the stamp's.
    numba writes an entry as soon as it has compiled it; where it cannot (no writable folder, a function it cannot
    cache) the entry is missing.  Reads numba's private cache objects (0.5x–0.6x); anything unexpected reads as
    not cached."""
    try:
        from numba.core.caching import NullCache
        from numba.core.dispatcher import Dispatcher

        package, in_folder = (FAMILIES[family][0], False) if family else ("", True)
        for name, module in list(sys.modules.items()):
            if module is None or not (name == "lineanalog" or name.startswith("lineanalog.")):
                continue
            for value in list(vars(module).values()):
                if not isinstance(value, Dispatcher) or isinstance(value._cache, NullCache):
                    continue
                cache = value._cache
                if package and (name == package or name.startswith(package + ".")):
                    in_folder = in_folder or os.path.normcase(cache.cache_path) == os.path.normcase(folder)
                misses = [sig for sig, count in value._cache_misses.items() if count]
                if not misses:
                    continue
                index = cache._cache_file._load_index()
                codegen = value.targetctx.codegen()
                for sig in misses:
                    entry = index.get(cache._index_key(sig, codegen))
                    if entry is None or not os.path.isfile(os.path.join(cache.cache_path, entry)):
                        return False
        return in_folder
    except Exception:  # noqa: BLE001  (numba's private objects changed: no stamp, the cold route as before)
        return False


def cold_route() -> bool:
    """Whether a small job takes the numpy path while the kernels it needs are not compiled yet: where the
    compilation is announced (:func:`announce_compilation`: the command line), whose user reads the notice that
    says so and how to end it (``lineanalog compile``).  A library call compiles on first use as it always did:
    a notebook's loop of solves would otherwise stay on the slower path, silently, until told."""
    return _ANNOUNCE["stream"] is not None


def cold_notice(numpy_seconds: float) -> None:
    """Say once, on the stream of :func:`announce_compilation` (the command line's stderr; the library is silent),
    that the kernels are not compiled yet and this job takes the numpy path, and how to compile them."""
    with _ANNOUNCE_LOCK:
        if _ANNOUNCE["cold"]:
            return
        _ANNOUNCE["cold"] = True
    _say(f"lineanalog: the compiled kernels are not built for this machine yet, so this run takes the numpy path "
         f"(about {numpy_seconds:.1f} s of CPU time by its cost model) rather than wait for numba to compile them.  "
         f"`lineanalog compile` builds them once ({COMPILE_TIME}), as does a run of this kind too large for the numpy "
         f"path; runs like this one are then {COLD_SPEEDUP} faster.")


COMPILE_TIME = "1-2 minutes of CPU time"
"""What ``lineanalog compile`` takes on a cold cache, as the notice says: 108 s of CPU time at load 5.6
(benchmarks/README.md, "The first run on a fresh install")."""

COLD_SPEEDUP = "2-4x"
"""How much faster a run the notice is shown for is once the kernels are compiled, as the notice says: ``lineanalog
run`` as typed, CPU time, the numpy route of an empty cache against the compiled path after ``lineanalog compile``,
in turns at load 7.5–11: adan56 12.9 → 4.1 s, pwdb-baseline 17.6 → 4.4 s, stergiopulos1992-55 6.3 → 3.3 s
(benchmarks/README.md, "The first run on a fresh install")."""


_ANNOUNCE = {"stream": None, "listening": False, "started": None, "seconds": 0.0, "kernels": 0, "each": {},
             "cold": False}
_ANNOUNCE_LOCK = threading.Lock()


def announce_compilation(stream=None) -> None:
    """Say on ``stream`` (default ``sys.stderr``) when numba starts compiling lineanalog's kernels, and at exit how
    long it took.

    That happens on a cache miss only — the first run after installing or upgrading lineanalog, or with a new
    ``NUMBA_CACHE_DIR`` — and takes tens of seconds, where a cached start takes a fraction of one: a command must
    not sit silent meanwhile.  Loading kernels from the cache says nothing.  The command line turns it on; the
    library is silent unless asked.  numba's own compile event (``numba:compile``, fired on cache misses only) is
    listened to from the first use of a compiled module on, so numba is still not imported here.
    """
    _ANNOUNCE["stream"] = stream if stream is not None else sys.stderr
    if "numba" in sys.modules:
        _listen_for_compilation()


def _listen_for_compilation() -> None:
    with _ANNOUNCE_LOCK:
        if _ANNOUNCE["listening"]:
            return
        _ANNOUNCE["listening"] = True
    import atexit
    import time

    from numba.core import event

    frames = threading.local()  # per thread: [name, start, seconds of the kernels compiled inside] of each kernel

    class _Announcer(event.Listener):
        """Times each of lineanalog's kernels on its own: numba compiles the kernels a kernel calls while it types
        it, inside its own compile event, so a kernel's time less the times of the kernels compiled inside it is
        its own (numba's own helpers compiled inside are counted in the kernel that needs them)."""

        def on_start(self, data):
            dispatcher = data.data.get("dispatcher") if isinstance(data.data, dict) else None
            function = getattr(dispatcher, "py_func", None)
            stack = frames.__dict__.setdefault("stack", [])
            if not (getattr(function, "__module__", "") or "").startswith("lineanalog"):
                stack.append(None)  # balanced by its end; its time stays with the kernel around it
                return
            now = time.perf_counter()
            stack.append([getattr(function, "__name__", "?"), now, 0.0])
            with _ANNOUNCE_LOCK:
                _ANNOUNCE["kernels"] += 1
                if _ANNOUNCE["started"] is None:
                    _ANNOUNCE["started"] = now
                    _say("lineanalog: compiling the numerical kernels for this machine, once after installing or "
                         "upgrading (about half a minute of CPU time, longer on a busy machine; numba caches them "
                         "for later runs, and `lineanalog compile` builds all of them ahead) ...")

        def on_end(self, data):
            stack = frames.__dict__.setdefault("stack", [])
            frame = stack.pop() if stack else None
            if frame is None:
                return
            name, start, inside = frame
            seconds = time.perf_counter() - start
            outer = next((f for f in reversed(stack) if f is not None), None)
            with _ANNOUNCE_LOCK:
                if outer is None:
                    _ANNOUNCE["seconds"] += seconds
                else:
                    outer[2] += seconds
                each = _ANNOUNCE["each"]
                each[name] = each.get(name, 0.0) + seconds - inside

    event.register("numba:compile", _Announcer())
    atexit.register(_report_compilation)


def _say(text: str) -> None:
    stream = _ANNOUNCE["stream"]
    if stream is not None:
        try:
            print(text, file=stream, flush=True)
        except (OSError, ValueError):  # a closed or vanished stream: the note is not worth an error
            pass


def _report_compilation() -> None:
    if _ANNOUNCE["kernels"]:
        slowest = sorted(_ANNOUNCE["each"].items(), key=lambda item: -item[1])[:3]
        shares = ", ".join(f"{name} {seconds:.0f} s" for name, seconds in slowest)
        _say(f"lineanalog: {_ANNOUNCE['kernels']} kernels compiled in {_ANNOUNCE['seconds']:.0f} s ({shares}"
             f"{', …' if len(_ANNOUNCE['each']) > 3 else ''}: each kernel's own time, without the kernels it calls); "
             "later runs load them from the cache")


_POOL = None
_POOL_LOCK = threading.Lock()


def thread_pool():
    """The package's worker threads (one per core, at least two), for compiled loops that release the GIL."""
    global _POOL
    with _POOL_LOCK:  # two first calls at once must not make two pools
        if _POOL is None:
            from concurrent.futures import ThreadPoolExecutor

            _POOL = ThreadPoolExecutor(max_workers=max(2, os.cpu_count() or 2), thread_name_prefix="lineanalog")
    return _POOL
