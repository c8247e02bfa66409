"""Outputs all or nothing: ``-o`` checked before any work, results moved in only when all can be, every OS error one
line naming the path, SIGTERM unwinding like Ctrl-C, and a failed run leaving the output folder as it was."""

from __future__ import annotations

import errno
import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import pytest

import lineanalog
from lineanalog.cli import main
from lineanalog.errors import OutputError
from lineanalog.io import files
from lineanalog.io.files import STAGING_PREFIX, atomic_write_text, check_output_directory, staged_directory

RUN_RESULTS = ["along_vessels.csv", "input_impedance.csv", "input_impedance.png", "pressure_along_paths.png",
               "results.npz"]
ROOT = Path(lineanalog.__file__).resolve().parents[1]  # the checkout whose lineanalog the subprocesses import


def snapshot(folder: Path) -> dict:
    """Every entry below ``folder``: relative path -> bytes (files) or None (folders)."""
    return {p.relative_to(folder).as_posix(): (None if p.is_dir() else p.read_bytes())
            for p in sorted(folder.rglob("*"))}


def staging_leftovers(folder: Path) -> list:
    return [p.name for p in folder.iterdir() if p.name.startswith(STAGING_PREFIX)] if folder.is_dir() else []


def one_error_line(stderr: str) -> str:
    lines = [line for line in stderr.splitlines() if line.strip()]
    assert len(lines) == 1, stderr
    assert "Traceback" not in stderr
    return lines[0]


@pytest.fixture
def earlier(tmp_path):
    """An output folder holding an earlier run's results (and a file of the user's)."""
    out = tmp_path / "out"
    out.mkdir()
    for name in RUN_RESULTS:
        (out / name).write_bytes(f"earlier {name}\n".encode())
    (out / "notes.txt").write_text("mine\n")
    return out


@pytest.fixture
def no_solve(monkeypatch):
    """Fail the test if a command gets as far as solving."""
    import lineanalog.frequency.solver as solver

    def refuse(*args, **kwargs):
        raise AssertionError("solved although -o was bad")

    monkeypatch.setattr(solver, "solve", refuse)


# -- the blocked name ----------------------------------------------------------------------------------------------

def test_a_result_name_that_is_a_folder_changes_nothing(earlier, capsys, no_solve):
    """DIR/results.npz a folder: one message, before solving, and every earlier file byte-identical."""
    (earlier / "results.npz").unlink()
    (earlier / "results.npz").mkdir()
    (earlier / "results.npz" / "inside.txt").write_text("x")
    before = snapshot(earlier)
    assert main(["run", "bifurcation", "-o", str(earlier)]) == 1
    line = one_error_line(capsys.readouterr().err)
    assert "results.npz" in line and "is a folder" in line
    assert snapshot(earlier) == before


def test_a_blocked_name_at_the_move_moves_nothing(earlier):
    """Checked again when the results are moved in: a result whose name is a folder stops all of them."""
    (earlier / "results.npz").unlink()
    (earlier / "results.npz").mkdir()
    before = snapshot(earlier)
    with pytest.raises(OutputError, match=r"results\.npz: is a folder.*nothing in .* was changed"):
        with staged_directory(earlier) as staging:
            for name in RUN_RESULTS:
                atomic_write_text(staging / name, "new")
    assert snapshot(earlier) == before


def test_a_file_where_a_results_subfolder_goes(earlier):
    (earlier / "figures").write_text("a file")
    before = snapshot(earlier)
    with pytest.raises(OutputError, match="figures: is a file"):
        with staged_directory(earlier) as staging:
            atomic_write_text(staging / "a.csv", "new")
            atomic_write_text(staging / "figures" / "b.png", "new")
    assert snapshot(earlier) == before


def test_a_failed_move_half_way_puts_everything_back(earlier, monkeypatch, capsys):
    """The third rename into DIR fails: the two already moved are taken out and the earlier files restored."""
    real = os.replace
    moves = []

    def replace(source, target):
        if Path(target).parent == earlier and STAGING_PREFIX in str(source) and "previous" not in str(source):
            moves.append(target)  # a result moved in (not an earlier file put back)
            if len(moves) == 3:
                raise OSError(errno.EIO, os.strerror(errno.EIO), str(target))
        return real(source, target)

    before = snapshot(earlier)
    monkeypatch.setattr(os, "replace", replace)
    assert main(["run", "bifurcation", "-o", str(earlier), "--no-error-estimate"]) == 1
    line = one_error_line(capsys.readouterr().err)
    assert "EIO" in line and str(moves[-1]) in line and "nothing in" in line
    assert len(moves) == 3
    monkeypatch.setattr(os, "replace", real)
    assert snapshot(earlier) == before
    assert staging_leftovers(earlier) == []


def test_all_results_replace_the_earlier_ones_on_success(earlier, capsys):
    assert main(["run", "bifurcation", "-o", str(earlier), "--no-error-estimate"]) == 0
    after = snapshot(earlier)
    assert sorted(after) == sorted(RUN_RESULTS + ["notes.txt"])
    assert after["notes.txt"] == b"mine\n"
    assert all(not after[name].startswith(b"earlier") for name in RUN_RESULTS)


# -- -o checked before any work ------------------------------------------------------------------------------------

def test_output_naming_a_file(tmp_path, capsys, no_solve):
    target = tmp_path / "results.txt"
    target.write_text("keep me")
    assert main(["run", "bifurcation", "-o", str(target)]) == 1
    line = one_error_line(capsys.readouterr().err)
    assert str(target) in line and "is a file" in line
    assert target.read_text() == "keep me"


def test_output_below_a_file(tmp_path, capsys, no_solve):
    blocker = tmp_path / "results.txt"
    blocker.write_text("keep me")
    assert main(["run", "bifurcation", "-o", str(blocker / "out")]) == 1
    line = one_error_line(capsys.readouterr().err)
    assert str(blocker / "out") in line and "is a file, so no folder can be made below it" in line
    assert blocker.read_text() == "keep me"


def work_entered(call):
    """``call()``'s value and the names of the work functions it entered (building a circuit, solving, the
    theory's line solutions, the transient), seen by a profile hook on their code objects — so a command that
    imported them by name at module level is seen as well as one that imports them lazily."""
    from lineanalog.circuit.cells import build_circuit
    from lineanalog.frequency.solver import solve
    from lineanalog.physics.theory import integrate_line, solve_line
    from lineanalog.time.transient import simulate

    work = {function.__code__ for function in (build_circuit, solve, integrate_line, solve_line, simulate)}
    entered = []

    def watch(frame, event, arg):
        if event == "call" and frame.f_code in work:
            entered.append(frame.f_code.co_name)

    sys.setprofile(watch)
    try:
        value = call()
    finally:
        sys.setprofile(None)
    return value, entered


def test_the_work_watch_sees_a_command_work(tmp_path):
    # the check below must be able to fail: a command that goes ahead enters the work functions
    status, entered = work_entered(lambda: main(["pulse", "bifurcation", "--no-plots", "-o", str(tmp_path / "o")]))
    assert status == 0 and {"build_circuit", "solve"} <= set(entered)


@pytest.mark.parametrize("command", [["step", "bifurcation", "--cells", "4"], ["pulse", "bifurcation"],
                                     ["reflect", "bifurcation"], ["analogue", "bifurcation"],
                                     ["validate", "--quick"], ["compare"]])
def test_every_command_checks_its_folder_first(tmp_path, capsys, command):
    target = tmp_path / "a-file"
    target.write_text("keep me")
    # refused before the work (validate and compare take minutes): none of the functions that do a command's work
    # is entered (work_entered: a profile hook, however the command imported them)
    status, entered = work_entered(lambda: main(command + ["-o", str(target)]))
    assert status == 1
    assert not entered, entered
    assert "is a file" in one_error_line(capsys.readouterr().err)
    assert target.read_text() == "keep me"


@pytest.mark.parametrize("command", ["export", "import"])
def test_file_outputs_that_are_folders(tmp_path, capsys, command):
    folder = tmp_path / "a-folder"
    folder.mkdir()
    (tmp_path / "tree.yaml").write_text("project_name: x\n")
    arguments = ["export", "bifurcation"] if command == "export" else ["import", str(tmp_path / "tree.yaml")]
    assert main(arguments + ["-o", str(folder)]) == 1
    line = one_error_line(capsys.readouterr().err)
    assert str(folder) in line and "is a folder" in line


def test_unwritable_folder_simulated(tmp_path, monkeypatch, capsys, no_solve):
    """os.access says the folder is not writable (what a non-root user meets after chmod 0o555)."""
    out = tmp_path / "out"
    out.mkdir()
    real = os.access
    monkeypatch.setattr(os, "access", lambda path, mode, **kw: False if Path(path) == out else real(path, mode, **kw))
    assert main(["run", "bifurcation", "-o", str(out)]) == 1
    line = one_error_line(capsys.readouterr().err)
    assert str(out) in line and "Permission denied (EACCES)" in line
    assert list(out.iterdir()) == []


def test_read_only_file_system_simulated(tmp_path, monkeypatch, capsys, no_solve):
    """A read-only file system below a folder that does not exist yet: refused, nothing created."""
    out = tmp_path / "new" / "out"
    real_access, real_statvfs = os.access, os.statvfs

    class ReadOnly:
        f_flag = os.ST_RDONLY

    monkeypatch.setattr(os, "access", lambda path, mode, **kw: False if Path(path) == tmp_path
                        else real_access(path, mode, **kw))
    monkeypatch.setattr(os, "statvfs", lambda path: ReadOnly() if Path(path) == tmp_path else real_statvfs(path))
    assert main(["run", "bifurcation", "-o", str(out)]) == 1
    line = one_error_line(capsys.readouterr().err)
    assert str(out) in line and "Read-only file system (EROFS)" in line
    assert not (tmp_path / "new").exists()


def test_read_only_folder_for_real(tmp_path, capsys, no_solve):
    """chmod 0o555 on the folder.  As root, permissions do not stop writes (os.access says writable), so the check
    cannot be made with a real folder there; the two tests above simulate it."""
    out = tmp_path / "out"
    out.mkdir()
    out.chmod(0o555)
    try:
        if os.access(out, os.W_OK):
            pytest.skip("running as root: a 0o555 folder stays writable, nothing to refuse")
        assert main(["run", "bifurcation", "-o", str(out)]) == 1
        line = one_error_line(capsys.readouterr().err)
        assert str(out) in line and "EACCES" in line
    finally:
        out.chmod(0o755)


def test_check_output_directory_creates_nothing(tmp_path):
    check_output_directory(tmp_path / "a" / "b" / "c", ["x.csv", "sub/y.png"])
    assert list(tmp_path.iterdir()) == []


# -- operating-system errors while writing -------------------------------------------------------------------------

@pytest.mark.parametrize("code", [errno.ENOSPC, errno.EROFS, errno.EACCES, errno.EFBIG, errno.ENOTDIR,
                                  errno.EISDIR, errno.EDQUOT])
def test_write_errors_are_one_line_naming_the_path(earlier, monkeypatch, capsys, code):
    import lineanalog.io.results as results

    def refuse(path, text):
        raise OSError(code, os.strerror(code), str(path))

    monkeypatch.setattr(results, "atomic_write_text", refuse)
    before = snapshot(earlier)
    assert main(["run", "bifurcation", "-o", str(earlier), "--no-error-estimate"]) == 1
    line = one_error_line(capsys.readouterr().err)
    # named at its place in DIR (not in the hidden staging folder), with the system's words and the errno name
    assert f"{earlier / 'input_impedance.csv'}: {os.strerror(code)} ({errno.errorcode[code]})" in line
    assert STAGING_PREFIX not in line
    assert snapshot(earlier) == before


def test_read_only_file_system_while_writing(tmp_path, monkeypatch, capsys):
    """Every rename refused with EROFS (the folder passed the checks, then the file system went read-only)."""
    real = os.replace

    def replace(source, target):
        if str(tmp_path) in str(target):
            raise OSError(errno.EROFS, os.strerror(errno.EROFS), str(source), None, str(target))
        return real(source, target)

    monkeypatch.setattr(os, "replace", replace)
    out = tmp_path / "deep" / "out"
    assert main(["run", "bifurcation", "-o", str(out), "--no-error-estimate", "--no-plots"]) == 1
    line = one_error_line(capsys.readouterr().err)
    assert "Read-only file system (EROFS)" in line and str(out) in line
    assert not (tmp_path / "deep").exists()  # the folders made for the results are gone again


def test_a_failed_run_creates_no_folder(tmp_path, capsys):
    """A netlist that cannot be solved: -o did not exist, and still does not."""
    text = lineanalog.examples.path("uniform-closed").read_text().replace(
        "frequency_range = { start = 0.25, stop = 20, count = 80 }", "frequencies = [0, 1]")
    (tmp_path / "closed.toml").write_text(text)
    out = tmp_path / "a" / "b"
    assert main(["run", str(tmp_path / "closed.toml"), "-o", str(out)]) == 1
    assert not (tmp_path / "a").exists()


def test_an_error_in_the_block_removes_the_folders_it_made(tmp_path):
    out = tmp_path / "x" / "y"
    with pytest.raises(RuntimeError):
        with staged_directory(out) as staging:
            atomic_write_text(staging / "a.csv", "1")
            raise RuntimeError("stop")
    assert list(tmp_path.iterdir()) == []


def test_atomic_write_removes_the_folders_it_made(tmp_path, monkeypatch):
    target = tmp_path / "new" / "deck.cir"

    def refuse(self, *args, **kwargs):
        raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC))

    monkeypatch.setattr(Path, "write_text", refuse)
    with pytest.raises(OutputError, match=r"deck\.cir: No space left on device \(ENOSPC\)"):
        atomic_write_text(target, "deck")
    assert list(tmp_path.iterdir()) == []


def test_export_to_a_full_disk_is_one_line(tmp_path, monkeypatch, capsys):
    real = os.replace

    def replace(source, target):
        if str(target).endswith("deck.cir"):
            raise OSError(errno.ENOSPC, os.strerror(errno.ENOSPC), str(source))
        return real(source, target)

    monkeypatch.setattr(os, "replace", replace)
    deck = tmp_path / "decks" / "deck.cir"
    assert main(["export", "bifurcation", "-o", str(deck)]) == 1
    line = one_error_line(capsys.readouterr().err)
    assert f"{deck}: No space left on device (ENOSPC)" in line
    assert not (tmp_path / "decks").exists()


def test_interrupt_while_writing_leaves_the_folder_as_it_was(earlier, monkeypatch, capsys):
    import lineanalog.io.results as results

    def interrupt(*args, **kwargs):
        raise KeyboardInterrupt

    monkeypatch.setattr(results, "write_npz", interrupt)
    before = snapshot(earlier)
    assert main(["run", "bifurcation", "-o", str(earlier), "--no-error-estimate"]) == 130
    assert capsys.readouterr().err == ""
    assert snapshot(earlier) == before


def test_signals_during_the_move_wait_for_its_end(earlier, monkeypatch):
    """A SIGINT arriving while results are moved in is acted on once all are in.  Python's own SIGINT handler is put
    in place for the test: a process started in the background by a non-interactive shell (as CI may be) inherits
    SIGINT ignored, and an ignored signal is rightly left ignored."""
    previous = signal.signal(signal.SIGINT, signal.default_int_handler)
    real = os.replace
    sent = []

    def replace(source, target):
        real(source, target)
        if Path(target).parent == earlier and not sent:
            sent.append(target)
            signal.raise_signal(signal.SIGINT)

    monkeypatch.setattr(files.os, "replace", replace)
    try:
        with pytest.raises(KeyboardInterrupt):
            with staged_directory(earlier) as staging:
                for name in RUN_RESULTS:
                    atomic_write_text(staging / name, "new")
    finally:
        signal.signal(signal.SIGINT, previous)
    monkeypatch.setattr(files.os, "replace", real)
    assert sent
    assert all((earlier / name).read_text() == "new" for name in RUN_RESULTS)
    assert staging_leftovers(earlier) == []


# -- SIGTERM -------------------------------------------------------------------------------------------------------

def big_netlist(folder: Path) -> Path:
    """A uniform tube of 2000 cells at 40 frequencies: its along_vessels.csv (80,000 rows) takes a second or more
    to write, the window in which SIGTERM arrives."""
    text = lineanalog.examples.path("uniform-matched").read_text()
    text = text.replace("tolerance = 1e-3", "cells = 2000").replace("count = 81", "count = 40")
    assert "cells = 2000" in text and "count = 40" in text
    path = folder / "big.toml"
    path.write_text(text)
    return path


def run_and_terminate(netlist: Path, out: Path):
    """Start ``lineanalog run`` and send SIGTERM as soon as its staging folder appears in ``out``."""
    env = dict(os.environ, PYTHONPATH=os.pathsep.join([str(ROOT)] + [p for p in [os.environ.get("PYTHONPATH")] if p]))
    process = subprocess.Popen([sys.executable, "-W", "error", "-m", "lineanalog", "run", str(netlist), "-o", str(out),
                                "--csv", "all", "--no-plots", "--no-error-estimate"], stdout=subprocess.PIPE,
                               stderr=subprocess.PIPE, text=True, env=env, cwd=netlist.parent)
    deadline = time.monotonic() + 120
    try:
        while not staging_leftovers(out):
            if process.poll() is not None or time.monotonic() > deadline:
                out_text, err_text = process.communicate()
                pytest.fail(f"the run ended (status {process.returncode}) before its staging folder was seen:\n"
                            f"{out_text}\n{err_text}")
            time.sleep(0.005)
        time.sleep(0.05)  # well inside the writing of along_vessels.csv
        process.send_signal(signal.SIGTERM)
        out_text, err_text = process.communicate(timeout=120)
    finally:
        if process.poll() is None:
            process.kill()
            process.communicate()
    return process.returncode, out_text, err_text


def test_sigterm_while_writing_keeps_the_earlier_results(tmp_path):
    netlist = big_netlist(tmp_path)
    out = tmp_path / "out"
    out.mkdir()
    for name in ("along_vessels.csv", "input_impedance.csv", "results.npz"):
        (out / name).write_text(f"earlier {name}\n")
    (out / "notes.txt").write_text("mine\n")
    before = snapshot(out)
    status, printed, err = run_and_terminate(netlist, out)
    assert status == 128 + signal.SIGTERM, (status, err)
    assert "Traceback" not in err and printed == ""
    assert staging_leftovers(out) == []
    assert snapshot(out) == before


def test_sigterm_while_writing_a_new_folder_leaves_none(tmp_path):
    netlist = big_netlist(tmp_path)
    out = tmp_path / "new"
    status, _, err = run_and_terminate(netlist, out)  # out is made for the staging folder, and removed again
    assert status == 128 + signal.SIGTERM, (status, err)
    assert not out.exists()


def test_npz_writer_writes_the_bytes_of_savez(tmp_path, monkeypatch):
    """results.npz is written without savez's copies (lineanalog.io.results._write_npz), yet is savez's file byte
    for byte: C- and Fortran-ordered complex, real, integer, boolean, empty, strided, text and non-native arrays
    (zip timestamps frozen, since each member records the time it was written)."""
    import time as clock

    import numpy as np

    from lineanalog.io.results import _write_npz

    monkeypatch.setattr(clock, "time", lambda: 1.7e9)
    rng = np.random.default_rng(24)
    complex_c = rng.standard_normal((7, 5)) + 1j * rng.standard_normal((7, 5))
    arrays = {"f_Hz": np.linspace(0.0, 25.0, 7), "pressure_Pa": complex_c, "flow": np.asfortranarray(complex_c),
              "index": np.arange(4), "flags": np.array([True, False]), "empty": np.zeros((0, 3), dtype=complex),
              "strided": complex_c[:, ::2], "big_endian": np.arange(3, dtype=">f8"),
              "names": np.array(["aorta", "=a", "β"]), "metadata": np.array('{"units": "SI"}'),
              "scalar": np.array(2.5)}
    with open(tmp_path / "ours.npz", "wb") as handle:
        _write_npz(handle, arrays)
    with open(tmp_path / "savez.npz", "wb") as handle:
        np.savez(handle, **arrays)
    assert (tmp_path / "ours.npz").read_bytes() == (tmp_path / "savez.npz").read_bytes()
    with np.load(tmp_path / "ours.npz") as back:  # (and it reads back: zipfile checks each member's CRC-32)
        for name, value in arrays.items():
            assert back[name].dtype == value.dtype and np.array_equal(back[name], value)


@pytest.mark.parametrize("shape, backend", [(None, "compiled"), (None, "numpy"), ("pi", "auto"), ("exact", "auto")])
def test_results_npz_reads_back_every_array_bit_for_bit(tmp_path, shape, backend):
    """read_npz gives every array write_npz was handed, the same bits: T cells' flow samples (their branch flows,
    one sample per branch in branch order) written once and given back under their own name; π and exact cells'
    (the branch flow plus a share of the cell's shunt current) written as they are.  The file is the sum of its
    members: T cells' is smaller by the samples' bytes."""
    import json

    import numpy as np

    from lineanalog.io.results import read_npz, write_npz

    if backend == "compiled":
        pytest.importorskip("numba")
    solution = lineanalog.solve(lineanalog.examples.load("bifurcation"), shape=shape, backend=backend)
    path = write_npz(solution, tmp_path / "results.npz")
    with np.load(path, allow_pickle=False) as data:
        members = set(data.files)
        record = json.loads(str(data["metadata"]))
    t_cells = shape is None
    assert ("flow_samples_m3_per_s" in members) != t_cells  # written once where they are the branch flows
    assert record.get("flow_samples_m3_per_s") == ("branch_flow_m3_per_s" if t_cells else None)
    if not t_cells:  # (the samples differ from the branch flows: writing them once would lose them)
        assert not np.array_equal(solution.flow_samples[:, :solution.branch_flow.shape[1]], solution.branch_flow)
    back = read_npz(path)
    expected = {"f_Hz": solution.f, "pressure_Pa": solution.pressure_nodes,
                "branch_flow_m3_per_s": solution.branch_flow, "flow_samples_m3_per_s": solution.flow_samples,
                "input_impedance_Pa_s_per_m3": solution.input_impedance(), "node_vessel": solution.circuit.node_vessel}
    for name, value in expected.items():  # bit for bit: signed zeros and NaN payloads too
        assert back[name].dtype == value.dtype and back[name].shape == value.shape, name
        assert np.array_equal(back[name].view(np.uint8), np.ascontiguousarray(value).view(np.uint8)), name
    assert back["metadata"]["units"] == "SI" and list(back["node_names"]) == solution.circuit.node_names


def test_read_npz_reads_a_file_with_the_flow_samples_under_their_own_name(tmp_path):
    """A results.npz that holds every array under its own name (as written before the T cells' samples were
    written once) reads the same."""
    import numpy as np

    from lineanalog.io.results import _write_npz, read_npz

    samples = np.arange(6.0).reshape(2, 3) * (1 + 2j)
    with open(tmp_path / "old.npz", "wb") as handle:
        _write_npz(handle, {"branch_flow_m3_per_s": samples + 1, "flow_samples_m3_per_s": samples,
                            "metadata": np.array('{"units": "SI"}')})
    back = read_npz(tmp_path / "old.npz")
    assert np.array_equal(back["flow_samples_m3_per_s"], samples) and back["metadata"] == {"units": "SI"}
