"""The gain map on a real Dask cluster: one ``LocalCluster(processes=True, n_workers=2)`` for the
module. The CSV equals the in-process run's, file for file; a tile that raises is retried once, then
reported with its cells marked; cancel stops the cluster's work; resume runs only the missing tiles. Every
wait polls with a deadline."""

from __future__ import annotations

import threading
import warnings

import numpy as np
import pytest
import sweep_faults
from conftest import wait_for
from distributed import Client, LocalCluster

import fi_core as fc
from app.sweep import cli, grid, outputs, scenario
from app.sweep.cluster import DaskExecutor
from app.sweep.engine import SweepCancelledError, run_study, run_sweep
from app.sweep.executor import LocalExecutor
from app.sweep.store import TileStore, describe_study
from app.sweep.tiles import plan_tiles

DEADLINE = 120.0  # s: the machine is shared; every wait returns as soon as its condition holds


@pytest.fixture(scope="module")
def client():
    with warnings.catch_warnings():  # the health page's port 8787, taken by a cluster of a parallel test worker
        warnings.filterwarnings("ignore", message="Port .* is already in use")
        cluster = LocalCluster(n_workers=2, threads_per_worker=1, processes=True, dashboard_address=None)
    c = Client(cluster)
    yield c
    c.close()
    cluster.close()


@pytest.fixture(scope="module")
def small():
    sc = scenario.from_robot("ur5", "circle", duration=0.1)
    return sc, grid.make_grid(sc.params, shape=(4, 3))


def _same(a, b) -> None:
    for name in b.metrics:
        np.testing.assert_array_equal(a.metrics[name], b.metrics[name], err_msg=name)
    np.testing.assert_array_equal(a.final_q, b.final_q)
    np.testing.assert_array_equal(a.diverged, b.diverged)


def test_the_csv_on_the_cluster_equals_the_in_process_csv(client, tmp_path):
    args = ["--grid", "4x3", "--duration", "0.1", "--scenario", "circle", "--quiet"]
    assert cli.main([*args, "--out", str(tmp_path / "here")]) == 0  # one tile of 12 cells, in this process
    cluster_args = ["--scheduler", client.scheduler.address, "--tile-cells", "3"]
    assert cli.main([*args, *cluster_args, "--out", str(tmp_path / "dask")]) == 0  # 4 tiles on 2 workers
    here, there = (tmp_path / d / "sweep.csv" for d in ("here", "dask"))
    assert here.read_bytes() == there.read_bytes()
    assert len(list((tmp_path / "dask" / "tiles").glob("*.npz"))) == 4


def test_a_tile_that_raises_is_retried_once_then_reported(client, small, tmp_path):
    sc, g = small
    expected = run_sweep(sc, g, tile_cells=4)
    bad = float(g.y.values[1])  # the second row of cells: exactly one of the three 4-cell tiles
    once = sweep_faults.logging(sc, tmp_path / "once.log", fail_lambda=bad, fail_times=1)
    result = run_sweep(once, g, executor=DaskExecutor(client), tile_cells=4)
    _same(result, expected)  # the retry succeeded: nothing lost
    assert [hit for hit, _ in sweep_faults.read_log(tmp_path / "once.log")].count(1) == 2
    assert not result.failed.any() and result.errors == ()

    always = sweep_faults.logging(sc, tmp_path / "always.log", fail_lambda=bad, fail_times=99)
    result = run_sweep(always, g, executor=DaskExecutor(client), tile_cells=4)
    np.testing.assert_array_equal(result.failed, [[False] * 4, [True] * 4, [False] * 4])
    assert [hit for hit, _ in sweep_faults.read_log(tmp_path / "always.log")].count(1) == 2  # once, plus one retry
    assert len(result.errors) == 1 and "RuntimeError: injected fault" in result.errors[0]
    assert np.all(np.isnan(result.metrics["max_position_error"][1])) and np.all(np.isinf(result.score[1]))
    np.testing.assert_array_equal(
        result.metrics["max_position_error"][[0, 2]], expected.metrics["max_position_error"][[0, 2]]
    )
    outputs.write_csv([result], tmp_path / "marked.csv")
    rows = (tmp_path / "marked.csv").read_text().splitlines()[1:]
    assert [row.split(",")[-2] for row in rows] == ["0"] * 4 + ["1"] * 4 + ["0"] * 4  # the "failed" column


def test_the_same_retry_in_process(small, tmp_path):
    sc, g = small
    always = sweep_faults.logging(sc, tmp_path / "local.log", fail_lambda=float(g.y.values[0]), fail_times=99)
    result = run_sweep(always, g, executor=LocalExecutor(), tile_cells=4)
    assert result.failed[0].all() and not result.failed[1:].any() and "injected fault" in result.errors[0]
    assert [hit for hit, _ in sweep_faults.read_log(tmp_path / "local.log")].count(1) == 2


def test_resume_runs_only_the_tiles_not_on_disk(client, tmp_path):
    sc = scenario.from_robot("ur5", "circle", duration=0.4)
    g = grid.make_grid(sc.params, shape=(4, 3))
    tiles = len(plan_tiles(g, 2))  # 6 tiles of 2 cells
    first = sweep_faults.logging(sc, tmp_path / "first.log")
    study = describe_study([(first, g)], 2)
    cancel = threading.Event()

    def progress(fraction: float, message: str) -> None:
        if not message.startswith("0/"):  # a tile has finished (and is on disk): interrupt
            cancel.set()

    with pytest.raises(SweepCancelledError):
        run_study(
            [(first, g)],
            progress,
            cancel,
            executor=DaskExecutor(client),
            tile_cells=2,
            store=TileStore(tmp_path / "tiles", study, resume=False),
        )
    stored = len(list((tmp_path / "tiles").glob("*.npz")))
    assert 1 <= stored < tiles

    again = sweep_faults.logging(sc, tmp_path / "again.log")
    store = TileStore(tmp_path / "tiles", describe_study([(again, g)], 2), resume=True)
    result = run_study([(again, g)], executor=DaskExecutor(client), tile_cells=2, store=store)[0]
    assert len(sweep_faults.read_log(tmp_path / "again.log")) == tiles - stored  # one simulation per missing tile
    assert result.tiles_resumed == stored and result.tiles == tiles
    _same(result, run_sweep(sc, g, tile_cells=2))


def test_resume_refuses_another_study(tmp_path):
    sc = scenario.from_robot("ur5", "circle", duration=0.1)
    g = grid.make_grid(sc.params, shape=(2, 2))
    TileStore(tmp_path / "tiles", describe_study([(sc, g)], 2), resume=False)
    other = grid.make_grid(sc.params, shape=(3, 2))
    with pytest.raises(fc.InvalidParameterError, match=r"same study.*another axes"):
        TileStore(tmp_path / "tiles", describe_study([(sc, other)], 2), resume=True)


def test_cancel_stops_the_tiles_running_on_the_cluster(client):
    sc = scenario.from_robot("ur5", "line through singularity", duration=20.0)  # minutes if not stopped
    g = grid.make_grid(sc.params, shape=(4, 2))
    cancel = threading.Event()
    outcome = {}

    def run() -> None:
        try:
            run_sweep(sc, g, cancel=cancel, executor=DaskExecutor(client), tile_cells=4)
        except SweepCancelledError as exc:
            outcome["error"] = exc

    thread = threading.Thread(target=run)
    thread.start()
    busy = lambda: sum(len(tasks) for tasks in client.processing().values())  # noqa: E731
    assert wait_for(lambda: busy() == 2, timeout=DEADLINE), "the tiles did not start on both workers"
    cancel.set()
    thread.join(DEADLINE)
    assert not thread.is_alive() and "error" in outcome
    assert wait_for(lambda: busy() == 0, timeout=DEADLINE), f"still running: {client.processing()}"


def test_the_local_cluster_keeps_glibc_s_default_malloc_in_its_workers(monkeypatch):
    # Dask's MALLOC_TRIM_THRESHOLD_ also pins glibc's mmap threshold: large tiles then cost 1.6x per cell.
    import os

    # A nanny writes its variables into its parent's os.environ too (distributed's Nanny._start): the module's
    # default LocalCluster above left it here; a user's own setting would be respected, and so inherited.
    monkeypatch.delenv("MALLOC_TRIM_THRESHOLD_", raising=False)

    from app.sweep.cluster import ClusterSpec, open_executor

    with open_executor(ClusterSpec(workers=1)) as executor:
        seen = executor.client.run(lambda: os.environ.get("MALLOC_TRIM_THRESHOLD_"))
    assert list(seen.values()) == [None]
