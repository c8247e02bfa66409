"""The command line: check and run on bundled netlists, files written only when complete."""

from __future__ import annotations

import csv
import json
import subprocess
import sys

import numpy as np
import pytest

import lineanalog
from lineanalog.cli import main


def test_run_writes_results_and_plots(tmp_path, capsys):
    out = tmp_path / "out"
    assert main(["run", "bifurcation", "-o", str(out)]) == 0
    printed = capsys.readouterr().out
    assert "input impedance" in printed and "tree solver" in printed
    names = sorted(p.name for p in out.iterdir())
    assert names == ["along_vessels.csv", "input_impedance.csv", "input_impedance.png", "pressure_along_paths.png",
                     "results.npz"]
    with open(out / "input_impedance.csv") as handle:
        rows = list(csv.DictReader(handle))
    assert list(rows[0]) == ["f_Hz", "Zin_real_dyn_s_per_cm5", "Zin_imag_dyn_s_per_cm5", "Zin_modulus_dyn_s_per_cm5",
                             "Zin_phase_deg"]
    solution = lineanalog.solve(lineanalog.examples.load("bifurcation"))
    # CSV numbers carry 10 significant digits; 1e-9 relative covers the rounding of that format
    np.testing.assert_allclose([float(r["Zin_modulus_dyn_s_per_cm5"]) for r in rows],
                               np.abs(solution.input_impedance()) / 1e5, rtol=1e-9)
    with np.load(out / "results.npz") as data:  # closed here: an open NpzFile left to the collector warns later
        np.testing.assert_array_equal(data["pressure_Pa"], solution.pressure_nodes)
        meta = json.loads(str(data["metadata"]))
    assert meta["solver"] == "tree" and meta["units"] == "SI" and meta["losses"]["parent"]["viscous"] == "none"
    with open(out / "along_vessels.csv") as handle:
        header = next(csv.reader(handle))
    assert "P_modulus_dyn_per_cm2" in header and "s_cm" in header and "Q_real_ml_per_s" in header


def test_run_in_si_units(tmp_path):
    out = tmp_path / "si"
    assert main(["run", "trifurcation", "-o", str(out), "--units", "SI", "--no-plots"]) == 0
    header = (out / "input_impedance.csv").read_text().splitlines()[0]
    assert "Zin_real_Pa_s_per_m3" in header


def test_no_partial_output_after_a_solve_error(tmp_path):
    """A netlist that parses but cannot be solved (0 Hz with only closed ends) leaves the output folder empty."""
    text = lineanalog.examples.path("uniform-closed").read_text().replace(
        "frequency_range = { start = 0.25, stop = 20, count = 80 }", "frequencies = [0, 1]")
    path = tmp_path / "closed.toml"
    path.write_text(text)
    out = tmp_path / "out"
    result = subprocess.run([sys.executable, "-m", "lineanalog", "run", str(path), "-o", str(out)],
                            capture_output=True, text=True, timeout=120)
    assert result.returncode == 1 and "no return path" in result.stderr and "Traceback" not in result.stderr
    assert not out.exists() or list(out.iterdir()) == []


def test_failure_while_writing_leaves_nothing(tmp_path, monkeypatch):
    """An error after some files are written (here: plotting) removes the staged files, and the folder made for
    them: a failed run leaves -o as it was (here: not there)."""
    import lineanalog.plotting.run as plots

    def broken(*args, **kwargs):
        raise lineanalog.LineanalogError("plotting failed on purpose")

    monkeypatch.setattr(plots, "pressure_along_paths_figure", broken)
    out = tmp_path / "out"
    assert main(["run", "bifurcation", "-o", str(out)]) == 1
    assert not out.exists()


def test_failure_of_the_residual_check_leaves_nothing(tmp_path, monkeypatch, capsys):
    """The residual check runs in a second thread while the files are written; its error still reaches the user
    as one message, exit 1, and the files written meanwhile are not moved into place."""
    from lineanalog.frequency.solution import Solution

    def broken(self):
        raise lineanalog.LineanalogError("the residual check failed on purpose")

    monkeypatch.setattr(Solution, "residual", broken)
    out = tmp_path / "out"
    assert main(["run", "bifurcation", "-o", str(out), "--no-plots"]) == 1
    assert "the residual check failed on purpose" in capsys.readouterr().err
    assert not out.exists()


def test_check_prints_the_network(capsys):
    assert main(["check", "bifurcation"]) == 0
    printed = capsys.readouterr().out
    for phrase in ("vessels      3", "junctions: bifurcation", "left-end (windkessel)", "compliance",
                   "steady input resistance"):
        assert phrase in printed, phrase


def test_python_dash_m_and_version():
    result = subprocess.run([sys.executable, "-m", "lineanalog", "--version"], capture_output=True, text=True)
    assert result.returncode == 0 and lineanalog.__version__ in result.stdout


def test_import_is_light():
    """`import lineanalog` loads no plotting library and no solver until asked (the public names are lazy)."""
    code = ("import sys, lineanalog; lineanalog.parse_netlist; "
            "print(any(m.startswith('matplotlib') for m in sys.modules))")
    result = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert result.stdout.strip() == "False"


@pytest.mark.parametrize("name", lineanalog.examples.names())
def test_every_bundled_netlist_checks(name, capsys):
    assert main(["check", name]) == 0


def _commands_of(parser) -> set:
    import argparse

    action = next(a for a in parser._actions if isinstance(a, argparse._SubParsersAction))
    return set(action.choices)


def test_the_parser_of_a_named_command_is_built_alone_and_every_one_otherwise():
    """``lineanalog run ...`` registers the run command only (its module alone is imported); no command, an option
    first, a misspelt command or one whose module has another name (``import``) get every command, so that argparse
    can list the choices."""
    from lineanalog.cli import build_parser

    everything = _commands_of(build_parser())
    assert {"run", "check", "import", "pulse"} <= everything
    assert _commands_of(build_parser(["run", "bifurcation", "--no-plots"])) == {"run"}
    assert _commands_of(build_parser(["--debug", "check", "bifurcation"])) == {"check"}
    for argv in ([], ["--version"], ["rnu"], ["import", "deck.cir"], ["run.py"]):
        assert _commands_of(build_parser(argv)) == everything, argv
    assert build_parser(["run", "x", "-o", "out"]).parse_args(["run", "x", "-o", "out"]).output == "out"


# --- warnings ----------------------------------------------------------------------------------------------------
# uniform-closed's grid (every 0.25 Hz) holds the lossless tube's quarter-wave resonances (6.25 Hz and its multiples):
# its solve warns of them (DiscretisationWarning) and succeeds, so `run` on it is a real command that warns

def test_a_warning_a_command_emits_reaches_the_test_suite(tmp_path):
    # tests/conftest.py sets LINEANALOG_STRICT_WARNINGS: the suite's "error" filter raises the warning out of main
    # as out of any library call, so no command test passes over a warning it did not assert
    from lineanalog.frequency.error_estimate import DiscretisationWarning

    with pytest.raises(DiscretisationWarning, match=r"resonance .* 6\.25 Hz"):
        main(["run", "uniform-closed", "-o", str(tmp_path / "out"), "--no-plots"])
    assert not (tmp_path / "out").exists()  # raised out of the command: its staging folder was removed


def test_a_user_sees_a_warning_once_and_the_command_goes_on(tmp_path):
    # what a user gets, in a process of its own (pytest records the warnings its tests show, so their printing is
    # seen only outside it), even with the warning's class made an error by the interpreter's filters
    import os

    environment = {k: v for k, v in os.environ.items() if k != "LINEANALOG_STRICT_WARNINGS"}
    root = os.path.dirname(os.path.dirname(lineanalog.__file__))  # this tree's package, not the venv's
    result = subprocess.run([sys.executable, "-W", "error::UserWarning", "-m", "lineanalog", "run", "uniform-closed",
                             "-o", str(tmp_path / "out"), "--no-plots"], capture_output=True, text=True,
                            env=environment, cwd=root, timeout=300)
    assert result.returncode == 0, result.stderr
    warned = [line for line in result.stderr.splitlines() if "resonance" in line]
    assert len(warned) == 1 and warned[0].startswith("warning: Uniform tube, closed distal end: Z_in is at a resonance")
    assert "Traceback" not in result.stderr and (tmp_path / "out" / "results.npz").is_file()


def test_the_same_warning_thrice_is_shown_once_and_strict_raises_it(monkeypatch):
    import argparse
    import warnings

    from lineanalog import cli

    def handler(args):
        for _ in range(3):
            warnings.warn("the same place, three times", UserWarning, stacklevel=1)
        return 0

    monkeypatch.delenv("LINEANALOG_STRICT_WARNINGS")
    with warnings.catch_warnings(record=True) as caught:  # records what would be printed: after _run's filter
        assert cli._run(argparse.Namespace(command="x", handler=handler)) == 0
    assert [str(w.message) for w in caught] == ["the same place, three times"]
    assert cli._format_warning("text", UserWarning, "file.py", 1) == "warning: text\n"
    monkeypatch.setenv("LINEANALOG_STRICT_WARNINGS", "1")
    with pytest.raises(UserWarning, match="three times"):
        cli._run(argparse.Namespace(command="x", handler=handler))
    for value in ("0", "false", "No", ""):  # not strict
        monkeypatch.setenv("LINEANALOG_STRICT_WARNINGS", value)
        assert not cli.strict_warnings()
