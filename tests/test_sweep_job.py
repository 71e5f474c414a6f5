"""The sweep's worker-process job API: start, progress, cancel, the result (deadlines, never fixed sleeps)."""

from __future__ import annotations

import numpy as np
import pytest
from conftest import wait_for

import fi_core as fc
from app.sweep import engine, grid, job, scenario

DEADLINE = 60.0  # s: generous, the machine is shared; the tests poll and return as soon as the condition holds


def _poll_until(condition) -> bool:
    return wait_for(condition, timeout=DEADLINE, every=0.01)


@pytest.fixture(scope="module")
def small():
    sc = scenario.from_robot("ur5", "circle", duration=0.3)
    return sc, grid.make_grid(sc.params, shape=(3, 2))


def test_the_job_streams_progress_and_returns_the_in_process_result(small):
    sc, g = small
    sweep = job.SweepJob(sc, g)
    try:
        fractions = []
        assert _poll_until(lambda: fractions.append(sweep.poll().fraction) or sweep.state != "running")
        assert sweep.state == "done"
        result = sweep.result(timeout=DEADLINE)
    finally:
        sweep.close()
    assert fractions[-1] == 1.0 and all(b >= a for a, b in zip(fractions, fractions[1:], strict=False))
    expected = engine.run_sweep(sc, g)
    assert set(result.metrics) == set(expected.metrics)
    for name in expected.metrics:
        np.testing.assert_array_equal(result.metrics[name], expected.metrics[name])
    np.testing.assert_array_equal(result.final_q, expected.final_q)
    assert result.best == expected.best and result.grid.x.name == "gamma"
    assert result.units["max_position_error"] == "m"


def test_cancel_stops_the_worker_promptly():
    sc = scenario.from_robot("ur5", "line through singularity", duration=20.0)  # minutes if not cancelled
    g = grid.make_grid(sc.params, shape=(8, 8))
    sweep = job.SweepJob(sc, g)
    try:
        assert _poll_until(lambda: sweep.poll().fraction > 0.0), "no progress arrived"
        assert sweep.state == "running"
        sweep.cancel()
        assert sweep.wait(timeout=DEADLINE)
        # Stopped by the cancel, long before the end (the engine checks every n_steps / 200 steps): no
        # result, and the progress it reached is far from done.
        assert sweep.state == "cancelled" and sweep.poll().fraction < 0.5
        assert not sweep.worker_alive
        with pytest.raises(engine.SweepCancelledError, match="cancelled"):
            sweep.result(timeout=1.0)
    finally:
        sweep.close()


def test_a_failing_sweep_reports_the_error(small):
    sc, _ = small
    # A grid over a gain this scenario does not use: the worker reports the engine's error.
    bad = grid.Grid(
        grid.GainAxis("dls_delta", np.array([0.01, 0.02]), 0.03, "m²"),
        grid.GainAxis("lambda_p", np.array([1.0, 2.0]), 5.0, "1/s"),
    )
    sweep = job.SweepJob(sc, bad)
    try:
        with pytest.raises(job.SweepJobError, match="needs method 'dls'"):
            sweep.result(timeout=DEADLINE)
        assert sweep.state == "failed"
    finally:
        sweep.close()


def test_result_times_out_while_running_and_fork_is_refused(small):
    sc, _ = small
    with pytest.raises(fc.InvalidParameterError, match="invalid start method='fork'"):
        job.SweepJob(sc, grid.make_grid(sc.params, shape=(2, 2)), context="fork")
    long = scenario.from_robot("ur5", "circle", duration=20.0)
    sweep = job.SweepJob(long, grid.make_grid(long.params, shape=(8, 8)))
    try:
        with pytest.raises(job.SweepJobError, match="still running"):
            sweep.result(timeout=0.05)
    finally:
        sweep.close(timeout=120.0)  # time for a loaded machine's worker to start, see the cancel and say so
    assert sweep.state == "cancelled" and not sweep.worker_alive
