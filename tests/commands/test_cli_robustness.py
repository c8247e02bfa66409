"""The command line never prints a traceback and never interprets a name: unexpected errors in one line with a log
file, interrupts and closed pipes quiet, bundled names matched exactly, ``$`` in titles and names drawn as written,
names that would start a spreadsheet formula quoted in every CSV file."""

from __future__ import annotations

import csv
import os
import signal
import subprocess
import sys
from pathlib import Path

import pytest

import lineanalog
from lineanalog.cli import LOG_PREFIX, main
from lineanalog.io.results import csv_cell, csv_text

ROOT = Path(lineanalog.__file__).resolve().parents[1]  # the checkout whose lineanalog the subprocesses import


def lineanalog_process(*arguments, **kwargs):
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT)] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
    return subprocess.Popen([sys.executable, "-m", "lineanalog", *arguments], env=env, **kwargs)


def one_line(stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1 and "Traceback" not in stderr, stderr
    return lines[0]


# -- unexpected exceptions -----------------------------------------------------------------------------------------

@pytest.fixture
def broken_check(monkeypatch):
    import lineanalog.commands.check as check

    def boom(args):
        raise RuntimeError("boom: something nobody expected\nacross two lines")

    monkeypatch.setattr(check, "run", boom)


def test_unexpected_exception_is_one_line_and_a_log(tmp_path, monkeypatch, capsys, broken_check):
    monkeypatch.chdir(tmp_path)
    assert main(["check", "bifurcation"]) == 1
    captured = capsys.readouterr()
    line = one_line(captured.err)
    assert line.startswith("lineanalog check: internal error: RuntimeError: boom: something nobody expected")
    assert "a bug in lineanalog" in line and "please report it" in line
    logs = sorted(tmp_path.glob(f"{LOG_PREFIX}*.log"))
    assert len(logs) == 1 and logs[0].name in line
    text = logs[0].read_text()
    assert "Traceback (most recent call last)" in text and "RuntimeError: boom" in text and "in boom" in text
    assert "command: lineanalog check bifurcation" in text


def test_the_log_goes_beside_the_output_folder(tmp_path, monkeypatch, capsys):
    import lineanalog.commands.run as run

    def boom(args):
        raise ZeroDivisionError("division by zero")

    monkeypatch.setattr(run, "run", boom)
    monkeypatch.chdir(tmp_path)
    (tmp_path / "results").mkdir()
    out = tmp_path / "results" / "out"
    assert main(["run", "bifurcation", "-o", str(out)]) == 1
    line = one_line(capsys.readouterr().err)
    logs = list((tmp_path / "results").glob(f"{LOG_PREFIX}*.log"))
    assert len(logs) == 1 and "ZeroDivisionError" in logs[0].read_text()
    assert str(logs[0].relative_to(tmp_path)) in line
    assert not out.exists()  # the output folder itself is left alone


def test_debug_prints_the_trace_instead(tmp_path, monkeypatch, capsys, broken_check):
    monkeypatch.chdir(tmp_path)
    for arguments in (["--debug", "check", "bifurcation"], ["check", "bifurcation", "--debug"]):
        assert main(arguments) == 1
        err = capsys.readouterr().err
        assert "Traceback (most recent call last)" in err and "RuntimeError: boom" in err
        assert err.rstrip().splitlines()[-1].startswith("lineanalog check: internal error: RuntimeError")
    assert list(tmp_path.glob(f"{LOG_PREFIX}*.log")) == []


def test_unexpected_exception_in_a_subprocess(tmp_path):
    """The same from the real entry point: exit 1, one line on stderr, the log in the current folder."""
    script = ("import sys, lineanalog.commands.check as c\n"
              "def boom(args): raise RuntimeError('boom')\n"
              "c.run = boom\n"
              "from lineanalog.cli import main\n"
              "sys.exit(main(['check', 'bifurcation']))\n")
    env = dict(os.environ, PYTHONPATH=str(ROOT))
    result = subprocess.run([sys.executable, "-c", script], capture_output=True, text=True, cwd=tmp_path, env=env,
                            timeout=120)
    assert result.returncode == 1
    assert "internal error: RuntimeError: boom" in one_line(result.stderr)
    assert len(list(tmp_path.glob(f"{LOG_PREFIX}*.log"))) == 1


def test_keyboard_interrupt_is_quiet(monkeypatch, capsys):
    import lineanalog.commands.check as check
    from lineanalog.errors import Terminated

    def interrupt(args):
        raise KeyboardInterrupt

    monkeypatch.setattr(check, "run", interrupt)
    assert main(["check", "bifurcation"]) == 130
    assert capsys.readouterr().err == ""

    def terminate(args):
        raise Terminated(signal.SIGTERM)

    monkeypatch.setattr(check, "run", terminate)
    assert main(["check", "bifurcation"]) == 128 + signal.SIGTERM
    assert capsys.readouterr().err == ""


def test_the_sigterm_handler_is_put_back(monkeypatch):
    before = signal.getsignal(signal.SIGTERM)
    assert main(["check", "bifurcation"]) == 0
    assert signal.getsignal(signal.SIGTERM) is before


# -- a reader that stops reading -----------------------------------------------------------------------------------

def test_a_closed_pipe_is_quiet(tmp_path):
    """stdout closed by the reader before anything is printed: no traceback, no 'Exception ignored', exit 0, and
    the results are complete (they are written before the summary is printed)."""
    process = lineanalog_process("run", "bifurcation", "-o", str(tmp_path / "out"), "--no-error-estimate",
                                 stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path)
    process.stdout.close()
    err = process.stderr.read().decode()
    process.stderr.close()
    assert process.wait(timeout=120) == 0
    assert err == ""
    assert sorted(p.name for p in (tmp_path / "out").iterdir()) == [
        "along_vessels.csv", "input_impedance.csv", "input_impedance.png", "pressure_along_paths.png", "results.npz"]


def test_piped_into_head(tmp_path):
    """``lineanalog check bifurcation | head -1``: one line out, nothing on stderr, exit 0 from both."""
    writer = lineanalog_process("check", "bifurcation", stdout=subprocess.PIPE, stderr=subprocess.PIPE, cwd=tmp_path)
    head = subprocess.Popen(["head", "-1"], stdin=writer.stdout, stdout=subprocess.PIPE)
    writer.stdout.close()  # head holds the only reading end
    out, _ = head.communicate(timeout=120)
    err = writer.stderr.read().decode()
    writer.stderr.close()
    assert writer.wait(timeout=120) == 0 and head.returncode == 0
    assert len(out.decode().splitlines()) == 1 and "bifurcation" in out.decode()
    assert "Traceback" not in err and "Exception ignored" not in err and "BrokenPipe" not in err


# -- bundled names are names, not patterns -------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["*", "**", "bifurc*", "?ifurcation", "[b]ifurcation", "BIFURCATION", " "])
def test_glob_names_are_not_patterns(name, capsys):
    assert main(["check", name]) == 1
    line = one_line(capsys.readouterr().err)
    assert "bundled netlist" in line and "bifurcation, " in line and "trifurcation" in line
    assert "ok" not in capsys.readouterr().out


@pytest.mark.parametrize("name", ["*", "**", "bifurc*", "[b]ifurcation"])
def test_examples_match_exactly(name):
    with pytest.raises(KeyError, match="bundled netlists are: .*bifurcation"):
        lineanalog.examples.path(name)
    assert lineanalog.examples.path("bifurcation").name == "bifurcation.toml"
    assert len(lineanalog.examples.names()) == len(set(lineanalog.examples.names()))


# -- names and titles drawn as written -----------------------------------------------------------------------------

NAMES = {"parent": "=1+2 $x^{$", "left": "-left", "right": "@right", "bifurcation": "+split $",
         "left-end": "\tleft-end", "right-end": "=right-end"}  # '@' is reserved in node names, not in vessel names
# the reflection study names internal nodes after vessels, so there a vessel name with '@' is refused
REFLECT_NAMES = {**NAMES, "right": "+right"}


def odd_netlist(folder: Path, names=NAMES, count=5) -> Path:
    """The bundled bifurcation with a title that is not valid mathtext and names that would start formulas."""
    text = lineanalog.examples.path("bifurcation").read_text()
    text = text.replace('title = "A bifurcation with three-element Windkessel ends"', 'title = "cost $\\\\alpha^{$"')
    for old, new in names.items():
        text = text.replace(f'"{old}"', '"' + new.replace("\t", "\\t") + '"')
    text = text.replace("count = 81", f"count = {count}")
    path = folder / "odd.toml"
    path.write_text(text)
    network = lineanalog.read_netlist(path)
    assert network.title == "cost $\\alpha^{$" and "=1+2 $x^{$" in network.vessel_names
    return path


@pytest.mark.parametrize("command", [["run"], ["step", "--cells", "10"], ["pulse", "--harmonics", "5"], ["reflect"]])
def test_dollar_titles_and_names_in_plots(tmp_path, capsys, command):
    path = odd_netlist(tmp_path, REFLECT_NAMES if command[0] == "reflect" else NAMES)
    out = tmp_path / "out"
    assert main([command[0], str(path), "-o", str(out), *command[1:]]) == 0, capsys.readouterr().err
    pngs = sorted(out.glob("*.png"))
    assert pngs and all(p.stat().st_size > 1000 for p in pngs)
    assert "Traceback" not in capsys.readouterr().err


def test_plain_text_draws_dollars_as_written(tmp_path):
    """Unescaped, such a title cannot be drawn at all; escaped, it is plain text, mathtext is not invoked."""
    from matplotlib import cbook

    from lineanalog.plotting import plain, pyplot

    title = "cost $\\alpha^{$"
    plt = pyplot()
    fig, ax = plt.subplots()
    ax.set_title(title)
    with pytest.raises(ValueError):
        fig.savefig(tmp_path / "raw.png")
    ax.set_title(plain(title))
    fig.savefig(tmp_path / "plain.png")
    plt.close(fig)
    assert cbook.is_math_text(title) and not cbook.is_math_text(plain(title))
    assert not cbook.is_math_text(plain("a $ b $ c \\$ d $"))


def read_csv(path: Path) -> list[dict]:
    with open(path, newline="", encoding="utf-8") as handle:
        return list(csv.DictReader(handle))


def test_formula_names_are_quoted_in_along_vessels(tmp_path, capsys):
    path = odd_netlist(tmp_path)
    out = tmp_path / "out"
    assert main(["run", str(path), "-o", str(out), "--no-plots", "--no-error-estimate"]) == 0
    rows = read_csv(out / "along_vessels.csv")
    assert {r["vessel"] for r in rows} == {"'=1+2 $x^{$", "'-left", "'@right"}
    assert {r["node"] for r in rows} == {"root", "", "'+split $", "'\tleft-end", "'=right-end"}
    # numbers are not names: negative values stay numbers
    imaginary = [float(r["P_imag_dyn_per_cm2"]) for r in rows]
    assert min(imaginary) < 0 and all(not r["P_imag_dyn_per_cm2"].startswith("'") for r in rows)
    assert all(not r[k].startswith("'") for r in rows for k in r if k not in ("vessel", "node"))


def test_formula_names_are_quoted_in_every_table(tmp_path, capsys):
    path = odd_netlist(tmp_path, REFLECT_NAMES)
    dangerous = tuple("=+-@\t\r")
    for command, extra in (("step", ["--cells", "10"]), ("pulse", ["--harmonics", "5"]), ("reflect", [])):
        out = tmp_path / command
        assert main([command, str(path), "-o", str(out), "--no-plots", *extra]) == 0
        for table in out.glob("*.csv"):
            with open(table, newline="", encoding="utf-8") as handle:
                for row in csv.reader(handle):
                    for cell in row:
                        if cell.startswith(dangerous):
                            float(cell)  # only numbers may start so
    capsys.readouterr()


@pytest.mark.parametrize(("value", "written"), [
    ("=HYPERLINK(\"x\")", "'=HYPERLINK(\"x\")"), ("+1+2", "'+1+2"), ("-x", "'-x"), ("@SUM(A1)", "'@SUM(A1)"),
    ("\tname", "'\tname"), ("\rname", "'\rname"), ("aorta", "aorta"), ("", ""), ("-1.5e-3", "-1.5e-3"),
    ("+2", "+2"), ("-inf", "-inf"), (-2.5, -2.5), (3, 3)])
def test_csv_cell(value, written):
    assert csv_cell(value) == written


def test_csv_text_round_trip():
    text = csv_text(["name", "value"], [["=a,b", "-1"], ['say "hi"', "2"]])
    assert list(csv.reader(text.splitlines())) == [["name", "value"], ["'=a,b", "-1"], ['say "hi"', "2"]]
