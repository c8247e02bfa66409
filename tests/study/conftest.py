"""What the Dask tests of studies and of the cohort share: a LocalCluster of two single-threaded worker processes
for each test module, and a chunk callback that kills one busy worker."""

from __future__ import annotations

import os
import signal
from types import SimpleNamespace

import distributed
import pytest


@pytest.fixture(scope="module")
def client():
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=":0",
                                       silence_logs=40)
    with cluster, distributed.Client(cluster) as connection:
        yield connection


@pytest.fixture
def worker_killer(client):
    """``on_chunk``: a run's chunk callback that SIGKILLs the first worker it finds computing a task, once;
    ``killed``: that worker's address, once done; ``pids``: worker address → its process, taken before."""
    pids = client.run(os.getpid)
    killed = []

    def on_chunk(info):
        if killed:
            return
        busy = [address for address, tasks in client.processing().items() if tasks]
        if busy:
            killed.append(busy[0])
            os.kill(pids[busy[0]], signal.SIGKILL)

    return SimpleNamespace(on_chunk=on_chunk, killed=killed, pids=pids)
