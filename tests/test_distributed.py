"""dask.distributed execution: identical numbers to the serial run, and survival of a killed
worker (dask reschedules the chunks that were on it)."""

import os
import signal
import textwrap
import threading
import time

import numpy as np
import pytest

import workbench
from workbench.study import parse_study

distributed = pytest.importorskip("dask.distributed")

STUDY = textwrap.dedent("""
    [study]
    name = "dask-check"
    method = "sobol"
    samples = 2048
    seed = 99
    outputs = ["sustainable_mach", "log10(thrust_to_drag)"]
    num_resamples = 100
    [model]
    thrust = "ramjet"
    inlet_recovery = 1.0
    capture_area_m2 = 0.05
    reference_area_m2 = 0.05
    energy_density = 33.532
    air_density = 0.01204
    [parameters.drag_coefficient]
    distribution = "loguniform"
    low = 0.0005
    high = 0.005
    [parameters.induced_drag_factor]
    distribution = "uniform"
    low = 0.0
    high = 0.3
    [parameters.mass_kg]
    distribution = "uniform"
    low = 15.0
    high = 25.0
    [parameters.mach]
    distribution = "uniform"
    low = 3.0
    high = 8.0
""")

COMPARED = ("inputs", "sustainable_mach", "log10_thrust_to_drag", "status", "S1", "ST",
            "S1_conf")


@pytest.fixture(scope="module")
def serial():
    return workbench.run_study(parse_study(STUDY), chunk_size=1024)


def _same(a, b):
    for name in COMPARED:
        assert np.array_equal(a[name].values, b[name].values, equal_nan=True), name


@pytest.mark.slow
def test_local_cluster_two_workers_is_bit_identical(serial, tmp_path, monkeypatch):
    """--workers is honoured (the chunks go to a local dask cluster, even for a short run of
    a model that uses every core itself) and gives the same numbers."""
    from workbench.run.execution import executor

    sent = []
    real = executor._dask_chunks
    monkeypatch.setattr(executor, "_dask_chunks",
                        lambda *a, **k: sent.append(1) or real(*a, **k))
    ds = workbench.run_study(parse_study(STUDY), output=tmp_path / "d.nc", chunk_size=1024,
                             workers=2)
    assert sent
    _same(serial, ds)


@pytest.mark.slow
def test_killed_worker_is_survived(serial, tmp_path):
    cluster = distributed.LocalCluster(n_workers=2, threads_per_worker=1, processes=True,
                                       dashboard_address=None)
    client = distributed.Client(cluster)
    out = tmp_path / "k.nc"
    partial = out.with_name(out.name + ".partial")
    gate = tmp_path / "gate"
    killed = {}

    def hold(partial=str(partial), gate=str(gate)):
        # In each worker: once two chunks are saved, every chunk waits until the gate file
        # exists, so the killer finds a worker with a chunk in flight however fast or loaded
        # the machine is (a worker the nanny restarts runs without the hold).
        import glob
        import os
        import time

        from workbench.run.execution import executor

        real = executor.evaluate_rows

        def held(*args, **kwargs):
            while (len(glob.glob(os.path.join(partial, "chunk_*.npz"))) >= 2
                   and not os.path.exists(gate)):
                time.sleep(0.01)
            return real(*args, **kwargs)
        executor.evaluate_rows = held

    client.run(hold)

    def killer():
        # Kill, with SIGKILL, a worker that is processing a chunk right now, once two chunks
        # are finished: dask must reschedule its in-flight chunk for the run to complete.
        try:
            deadline = time.monotonic() + 600  # a guard against a hang, not a speed limit
            while time.monotonic() < deadline:
                if len(list(partial.glob("chunk_*.npz"))) >= 2:
                    busy = {w: keys for w, keys in client.processing().items() if keys}
                    if busy:
                        address, keys = sorted(busy.items())[0]
                        pid = client.run(os.getpid, workers=[address])[address]
                        os.kill(pid, signal.SIGKILL)
                        killed.update(pid=pid, in_flight=list(keys))
                        return
                time.sleep(0.01)
        finally:
            gate.touch()

    try:
        thread = threading.Thread(target=killer, daemon=True)
        thread.start()
        ds = workbench.run_study(parse_study(STUDY), output=out, chunk_size=256,
                                 scheduler=cluster.scheduler_address)
        thread.join(timeout=60)
    finally:
        client.close()
        cluster.close()
    assert "pid" in killed, "the worker was not killed during the run"
    assert killed["in_flight"], "the killed worker had no chunk in flight"
    _same(serial, ds)
    assert out.exists() and not partial.exists()
