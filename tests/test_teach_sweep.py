"""The gain map from the live session: the scenario is what the session runs, the sweep
runs in a worker process with progress and cancel through the session's commands, one at a time, and
applying a cell sets its gains in force. Every wait polls with a deadline."""

from __future__ import annotations

import os
import re

import numpy as np
import pytest
import viser
from conftest import wait_for

import fi_core as fc
from app.demo import Demo
from app.session import commands as cmd
from app.session import sweep_runner
from app.session import teach_commands as tc
from app.session.runner import Runner
from app.sweep import grid as grid_mod
from app.sweep import job


def wait_sweep(runner: Runner, predicate, timeout: float = 120.0):
    """Apply commands and poll the sweep (through published frames) until ``predicate(frame)`` or the deadline."""
    seen = {}

    def met() -> bool:
        seen["frame"] = runner.process_pending()
        return predicate(seen["frame"])

    if wait_for(met, timeout=timeout, every=0.05):
        return seen["frame"]
    raise AssertionError(f"sweep: condition not met within {timeout} s ({runner.frame.sweep})")


@pytest.fixture
def runner(ur5):
    r = Runner(ur5, ghosts=())
    yield r
    r.stop()


def test_the_scenario_from_the_session_is_what_the_session_runs(runner):
    """With Theta reset, the scenario's single-robot simulation and the live main arm step identically."""
    runner.submit(cmd.SetTargetSource("line through singularity"))
    runner.submit(cmd.SetJointLock(3, True))
    runner.submit(cmd.UpdateObstacle(enabled=True, alpha=5.0, control_points="joints"))
    runner.submit(cmd.UpdateParams.of(gamma=3e3, lambda_p=7.0))
    runner.advance(250)
    runner.submit(cmd.ResetTheta())
    runner.process_pending()
    s = runner.session
    scenario = sweep_runner.scenario_from_session(s)
    assert scenario.duration == pytest.approx(8.0)  # one period of the trajectory at speed 1
    assert scenario.params.joint_mask == s.params.joint_mask and scenario.params.obstacle is not None
    assert scenario.params.gamma == 3e3 and scenario.params.lambda_p == 7.0
    sim = scenario.simulation()
    for _ in range(300):
        expected = sim.step(scenario.dt)
    runner.advance(300)
    np.testing.assert_allclose(s.arms.main.q, sim.q, rtol=0, atol=1e-12)
    np.testing.assert_allclose(s.last_main_snapshot.position_ref, expected.position_ref, atol=1e-12)


def test_a_static_target_sweeps_five_seconds_and_a_bad_duration_is_refused(runner):
    assert sweep_runner.scenario_from_session(runner.session).duration == 5.0
    with pytest.raises(
        fc.InvalidParameterError, match=r"sweep duration=30.0: expected a number of seconds in \(0, 20\]"
    ):
        sweep_runner.scenario_from_session(runner.session, 30.0)


def test_a_small_sweep_runs_and_apply_sets_the_gains_in_force(runner):
    runner.submit(cmd.SetTargetSource("circle"))
    runner.submit(tc.StartSweep("gamma", "lambda_p", 3, 2, 0.2))
    frame = runner.process_pending()
    assert frame.sweep.state == "running" and "gain map" in frame.notice
    t0 = frame.t
    frame = wait_sweep(runner, lambda f: f.sweep.state != "running")
    assert frame.sweep.state == "done", frame.sweep.message
    result = frame.sweep.result
    assert result.grid.shape == (2, 3) and frame.sweep.image.ndim == 3 and frame.sweep.image.dtype == np.uint8
    assert "best cell" in frame.sweep.message
    assert frame.t == t0  # the session did not step meanwhile (nothing advanced it): the sweep ran elsewhere
    runner.submit(tc.ApplySweepCell((1, 2)))
    frame = runner.process_pending()
    assert frame.params.gamma == pytest.approx(result.grid.x.values[2])
    assert frame.params.lambda_p == pytest.approx(result.grid.y.values[1])
    assert runner.session.arms.main.params.gamma == pytest.approx(result.grid.x.values[2])
    runner.submit(tc.ApplySweepCell(None))
    frame = runner.process_pending()
    iy, ix = result.best
    assert frame.params.gamma == pytest.approx(result.grid.x.values[ix]) and "applied" in frame.notice
    assert frame.params.lambda_p == pytest.approx(result.grid.y.values[iy])


@pytest.mark.parametrize(
    ("cell", "match"),
    [
        ((5, 0), r"gain map cell=\(5, 0\): expected \(iy, ix\) with iy in \[0, 0\], ix in \[0, 1\]"),
        ((0, -1), r"ix in \[0, 1\]"),
        (("a", 0), r"gain map cell"),
        ((0.5, 0), r"gain map cell"),
    ],
)
def test_a_bad_cell_is_refused(runner, cell, match):
    runner.submit(tc.StartSweep("gamma", "lambda_p", 2, 1, 0.05))
    wait_sweep(runner, lambda f: f.sweep.state == "done")
    gamma = runner.frame.params.gamma
    runner.submit(tc.ApplySweepCell(cell))
    frame = runner.process_pending()
    assert frame.notice.startswith("rejected") and frame.params.gamma == gamma
    assert re.search(match, frame.notice), frame.notice


def test_apply_without_a_map_or_on_another_robot_is_refused(runner, planar):
    runner.submit(tc.ApplySweepCell(None))
    assert "run one first" in runner.process_pending().notice
    runner.submit(tc.StartSweep("gamma", "lambda_p", 1, 2, 0.05))
    wait_sweep(runner, lambda f: f.sweep.state == "done")
    runner.session.install(planar, "planar_3r")  # as a robot switch does
    runner.submit(tc.ApplySweepCell(None))
    assert "of the robot running now" in runner.process_pending().notice


def test_progress_cancel_and_one_sweep_at_a_time(runner):
    runner.submit(cmd.SetTargetSource("line through singularity"))
    runner.submit(tc.StartSweep("gamma", "lambda_p", 12, 12, 20.0))  # long: minutes
    runner.process_pending()
    frame = wait_sweep(runner, lambda f: f.sweep.fraction > 0.0, timeout=60)
    assert frame.sweep.state == "running" and "cells" in frame.sweep.message
    worker = runner.session.teaching.sweeps.job
    assert os.getpriority(os.PRIO_PROCESS, worker.pid) == job.NICENESS  # the live simulation comes first
    runner.submit(tc.StartSweep("gamma", "lambda_p", 2, 2, 0.1))
    frame = runner.process_pending()
    assert "a sweep is already running" in frame.notice
    assert runner.session.teaching.sweeps.job is worker
    runner.submit(tc.CancelSweep())
    frame = wait_sweep(runner, lambda f: f.sweep.state != "running", timeout=60)
    assert frame.sweep.state == "cancelled" and frame.sweep.result is None
    assert not worker.worker_alive


@pytest.mark.parametrize(
    ("command", "match"),
    [
        (tc.StartSweep("gamma", "lambda_p", 0, 3), r"grid points=0"),
        (tc.StartSweep("gamma", "lambda_p", 65, 3), r"grid points=65"),
        (tc.StartSweep("gamma", "lambda_p", 2.5, 3), r"sweep grid x=2.5"),
        (tc.StartSweep("gamma", "lambda_p", "3", 3), r"sweep grid x='3'"),
        (tc.StartSweep("gamma", "gamma", 3, 3), r"two different gains"),
        (tc.StartSweep("power", "gamma", 3, 3), r"gain='power'"),
        (tc.StartSweep("dls_w0", "gamma", 3, 3), r"dls_w0 needs method 'dls'"),
        (tc.StartSweep("gamma", "lambda_p", 3, 3, float("nan")), r"sweep duration=nan"),
        (tc.StartSweep("gamma", "lambda_p", 3, 3, 25.0), r"sweep duration=25"),
    ],
)
def test_bad_sweep_requests_are_refused_with_the_valid_choices(runner, command, match):
    runner.submit(command)
    frame = runner.process_pending()
    assert frame.sweep.state == "idle" and frame.notice.startswith("rejected")
    assert re.search(match, frame.notice), frame.notice


def test_the_session_layer_sweep_matches_a_single_simulation_of_a_cell(runner):
    runner.submit(tc.StartSweep("gamma", "lambda_p", 2, 2, 0.1))
    runner.process_pending()
    scenario = sweep_runner.scenario_from_session(runner.session, 0.1)
    frame = wait_sweep(runner, lambda f: f.sweep.state == "done")
    result = frame.sweep.result
    grid = grid_mod.make_grid(scenario.params, "gamma", "lambda_p", shape=(2, 2))
    np.testing.assert_allclose(result.grid.x.values, grid.x.values)
    from app.sweep.engine import cell_params

    sim = scenario.simulation(cell_params(scenario, grid, (1, 0)))
    for _ in range(scenario.n_steps):
        sim.step(scenario.dt)
    np.testing.assert_allclose(result.final_q[1, 0], sim.q, atol=1e-9)


def test_the_panel_runs_a_sweep_and_shows_the_heat_maps(ur5):
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    demo = Demo(server, Runner(ur5, ghosts=()), {"ur5": ("ur5", None)})
    try:
        panel = demo.gui.teach.sweep
        assert not panel.gui_image.visible and not panel.gui_progress.visible
        panel.gui_nx.value, panel.gui_ny.value, panel.gui_duration.value = 2, 2, 0.1
        panel.gui_sweep.value = True  # a click, as the Reset button test does
        demo.runner.process_pending()
        demo.render_once()
        assert panel.gui_progress.visible and panel.gui_cancel.visible and panel.gui_sweep.disabled
        wait_sweep(demo.runner, lambda f: f.sweep.state == "done")
        demo.render_once()
        assert panel.gui_image.visible and panel.gui_image.image.shape == demo.runner.frame.sweep.image.shape
        assert not panel.gui_progress.visible and panel.gui_best.visible and "Done" in panel.gui_message.content
        assert "extend the range" in panel.gui_message.content  # on a 2 x 2 grid every cell is on the edge
    finally:
        demo.stop()
        server.stop()
