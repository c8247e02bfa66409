"""Studies on Dask: a LocalCluster of two worker processes gives the serial numbers bit for bit, a worker killed
mid-study loses nothing, and a study stopped after some chunks resumes to the same numbers.

Bit for bit, not to a tolerance: every variant is computed on its own, the same operations in the same order
wherever it runs, so any difference is a defect (a seed taken per chunk, a batch across variants, a solve path
chosen by the state of the process).  The clusters start worker processes, a few seconds each time; the studies are
small, so that the file runs in well under a minute.
"""

from __future__ import annotations

import os
import time

import numpy as np
import pytest

import lineanalog
from lineanalog.study import Analysis, Output, Parameter, Sampling, Study, open_results, run_study
from lineanalog.study.runner import run

OUTPUTS = ["zin", "pulse_pressure@root", "pressure@left-end", "reflection@bifurcation"]


def study(n=8, outputs=OUTPUTS, chunk_size=2):
    return Study(network="bifurcation",
                 parameters=[Parameter("area", ("vessel.left.area", "vessel.right.area"), low=0.5, high=2.0,
                                       scale="log"),
                             Parameter("r2", "termination.*.r2", low=-0.2, high=1.5, apply="factor"),
                             Parameter("sv", "source.inflow.stroke_volume", low=0.8, high=1.25, apply="factor")],
                 outputs=list(outputs), sampling=Sampling("lhs", samples=n, seed=5),
                 analysis=Analysis(frequencies=(0.0, 1.0, 4.0), harmonics=8, samples=16), chunk_size=chunk_size)


def assert_same_bits(a, b, names):
    for name in names + ["status"]:
        x, y = np.asarray(a[name].values), np.asarray(b[name].values)
        assert x.dtype == y.dtype and x.shape == y.shape, name
        assert x.tobytes() == y.tobytes(), f"{name} differs"
    assert [str(m) for m in a["message"].values] == [str(m) for m in b["message"].values]


@pytest.fixture(scope="module")
def serial():
    """The reference: serial, in memory.  Some variants fail (an R2 factor below 0), so failures are compared too."""
    ds = run_study(study())
    assert 0 < int(np.sum(ds["status"].values == 2)) < ds.sizes["variant"]
    return ds


def test_the_workers_run_this_lineanalog(client):
    """Worker processes import the package under test, not another copy on the path."""
    files = set(client.run(lambda: __import__("lineanalog").__file__).values())
    assert files == {lineanalog.__file__}


def test_the_local_cluster_keeps_glibcs_own_allocation_thresholds(monkeypatch):
    """Dask's nannies set MALLOC_TRIM_THRESHOLD_ in their workers' environment (the first assertion: so the test
    can fail), which switches off glibc's dynamic mmap threshold and made every array of 128 KiB or more a fresh,
    zeroed mapping (the cohort's system time, runner.NANNY_MALLOC_KEY); the LocalCluster a study starts does not."""
    import dask

    from lineanalog.study.runner import NANNY_MALLOC_KEY, executor

    assert dask.config.get(NANNY_MALLOC_KEY) is not None
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)
    with executor(workers=1) as runner:
        seen = runner.client.run(lambda: os.environ.get("MALLOC_TRIM_THRESHOLD_"))
    assert list(seen.values()) == [None]
    assert dask.config.get(NANNY_MALLOC_KEY) is not None  # the setting is left as it was


def test_two_workers_give_the_serial_numbers_bit_for_bit(client, serial):
    assert_same_bits(run_study(study(), client=client), serial, OUTPUTS)
    assert_same_bits(run_study(study(chunk_size=3), client=client), serial, OUTPUTS)  # whatever the chunks


def test_a_stopped_study_resumes_to_the_same_numbers(tmp_path, client, serial):
    """A test hook stops the study after two chunks: the partial store keeps them (and only them: the other
    variants are marked not computed); --resume on the cluster computes the rest, and the results equal the
    uninterrupted run."""
    store = tmp_path / "results.zarr"

    class Stop(Exception):
        pass

    def stop_after_two(info):
        if info.chunks_done == 2:
            raise Stop

    with pytest.raises(Stop):
        run_study(study(), store, on_chunk=stop_after_two)
    assert not store.exists()
    partial = open_results(tmp_path / "results.zarr.partial")
    assert partial["chunk_done"].values.tolist() == [True, True, False, False]
    assert (partial["status"].values[:4] > 0).all() and (partial["status"].values[4:] == 0).all()
    assert np.isnan(partial["pulse_pressure@root"].values[4:]).all()
    partial.close()
    result = run(study(), store, client=client, resume=True)
    assert (result.skipped, result.computed) == (2, 2)
    assert_same_bits(result.dataset, serial, OUTPUTS)
    assert result.dataset.attrs["complete"] == 1
    assert not (tmp_path / "results.zarr.partial").exists()


def test_the_command_line_on_a_running_scheduler(tmp_path, client, capsys):
    """``lineanalog sweep --scheduler ADDRESS`` runs on that cluster and writes the serial numbers."""
    from lineanalog.cli import main

    study_file = tmp_path / "study.toml"
    study_file.write_text('''
[study]
netlist = "bifurcation"
[[parameter]]
name = "area"
path = ["vessel.left.area", "vessel.right.area"]
low = 0.5
high = 2.0
[sampling]
method = "lhs"
samples = 6
seed = 2
[outputs]
names = ["pulse_pressure@root", "zin"]
[analysis]
frequencies = [0, 3]
harmonics = 8
''')
    out = tmp_path / "results.zarr"
    assert main(["sweep", str(study_file), "-o", str(out), "--scheduler", client.scheduler.address]) == 0
    assert "computed on 2 Dask workers" in capsys.readouterr().out
    from lineanalog.study import read_study

    expected = run_study(read_study(study_file))
    assert_same_bits(open_results(out), expected, ["pulse_pressure@root", "zin"])


def slow_square(variant):
    time.sleep(0.2)  # long enough that a chunk is in flight when the worker is killed
    return variant.parameters["area"] ** 2


def test_a_killed_worker_loses_nothing(client, serial, worker_killer):
    """One worker's process is killed (SIGKILL) while it computes a chunk; its nanny starts a new one, the scheduler
    recomputes the lost tasks, and the study ends with the serial numbers (the last test of the file: it leaves the
    module's cluster with a new worker)."""
    result = run(study(outputs=["pulse_pressure@root", Output("slow", slow_square)]), client=client,
                 on_chunk=worker_killer.on_chunk)
    killed = worker_killer.killed
    assert killed and killed[0] in worker_killer.pids
    assert killed[0] not in client.scheduler_info()["workers"]  # that process is gone
    assert_same_bits(result.dataset, serial, ["pulse_pressure@root"])
    area = serial["area"].values
    expected = np.where(serial["status"].values == 1, np.array([a**2 for a in area.tolist()]), np.nan)
    assert result.dataset["slow"].values.tobytes() == expected.tobytes()
