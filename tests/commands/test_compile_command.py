"""``lineanalog compile`` (issue 24, the first run on a fresh install): it compiles every kernel the runs use into
numba's cache, marks every kind of solve built, and says at once, without importing numba, that they are up to date."""

from __future__ import annotations

import os
import subprocess
import sys
from pathlib import Path

import pytest

from lineanalog.cli import main
from lineanalog.frequency.solver import compiled_available

ROOT = Path(__file__).resolve().parents[2]

AFTER = """
import sys
import lineanalog
from lineanalog import compiled
print(*(compiled.kernels_built(*compiled.kinds_of(family)) for family in compiled.FAMILIES))
compiled.announce_compilation(sys.stderr)
solution = lineanalog.solve(lineanalog.examples.load("stergiopulos1992-55"), estimate_error=True)
print(solution.metadata["backend"])
"""

AGAIN = """
import sys
from lineanalog.cli import main
status = main(["compile"])
print("numba" in sys.modules)
sys.exit(status)
"""


def _python(arguments, environment):
    return subprocess.run([sys.executable, "-W", "error", *arguments], cwd=ROOT, env=environment,
                          capture_output=True, text=True, timeout=3600)


@pytest.mark.skipif(not compiled_available(), reason="numba is not installed")
def test_compile_builds_what_a_run_needs_once_and_then_says_it_is_up_to_date(tmp_path):
    """An empty ``NUMBA_CACHE_DIR`` (a cold compile of every kernel: about two minutes of CPU time, the one such
    test here).  After it every kind reads as built; the 55-artery Womersley tree with its error estimate
    (above START_SECONDS on the numpy path, so the compiled path) then compiles nothing, which the notice of
    a compile would say on stderr; a second ``lineanalog compile`` says they are up to date without importing
    numba."""
    environment = {key: value for key, value in os.environ.items() if not key.startswith("NUMBA_")}
    environment["NUMBA_CACHE_DIR"] = str(tmp_path / "cache")
    first = _python(["-m", "lineanalog", "compile"], environment)
    assert first.returncode == 0, first.stderr
    for step in ("trees", "Womersley trees", "batches of networks", "Womersley's φ", "networks with loops",
                 "time-domain stepping"):
        assert f"  {step}: " in first.stdout and "kernels compiled" in first.stdout, (step, first.stdout)
    after = _python(["-c", AFTER], environment)
    assert after.returncode == 0, after.stderr
    assert after.stdout.split("\n")[:2] == ["True True True", "compiled"], after.stdout
    assert "compil" not in after.stderr and "not built" not in after.stderr, after.stderr
    again = _python(["-c", AGAIN], environment)
    assert again.returncode == 0, again.stderr
    assert "up to date" in again.stdout and again.stdout.strip().endswith("False"), again.stdout


def test_compile_without_numba_says_there_is_nothing_to_compile(monkeypatch, capsys):
    monkeypatch.setenv("LINEANALOG_NO_NUMBA", "1")
    assert main(["compile"]) == 0
    assert "nothing to compile" in capsys.readouterr().out
