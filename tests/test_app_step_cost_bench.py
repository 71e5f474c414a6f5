"""The app step-cost benchmark (benchmarks/app_step_cost.py) runs end to end and prints its table; no timings
are checked (they belong to the benchmark's output, not to a test)."""

from __future__ import annotations

import math
import re

import pytest
import viser

import fi_core as fc
from app.demo import Demo
from app.session import commands as cmd
from app.session.runner import Runner
from benchmarks import app_step_cost as bench

ROW = re.compile(r"^\| (\w+) \| ([\d.]+) µs \| ([\d.]+) µs \| ([\d.]+) ms \| ([\d.]+) ms \|$")


def test_quick_run_prints_only_the_table_with_positive_numbers(capsys):
    assert bench.main(["--quick", "--robots", "planar_3r"]) == 0
    out = capsys.readouterr().out
    lines = out.splitlines()
    assert lines[:2] == bench.HEADER.splitlines()  # nothing else on stdout (viser's banner goes to stderr)
    assert len(lines) == 3
    match = ROW.match(lines[2])
    assert match is not None, lines[2]
    assert match.group(1) == "planar_3r"
    values = [float(v) for v in match.groups()[1:]]
    assert all(math.isfinite(v) and v > 0.0 for v in values), values


def test_an_unknown_robot_is_refused_before_any_work_with_the_valid_choices():
    with pytest.raises(fc.InvalidParameterError, match=r"robot='nao'.*zebra_zero, planar_3r, ur5"):
        bench.main(["--quick", "--robots", "ur5", "nao"])


@pytest.mark.parametrize("rounds", ["0", "-3"])
def test_rounds_below_one_are_refused(rounds):
    with pytest.raises(fc.InvalidParameterError, match=rf"rounds={rounds}: expected an integer >= 1"):
        bench.main(["--rounds", rounds, "--robots", "ur5"])


def test_a_runner_that_does_not_play_the_trajectory_is_refused(ur5):
    runner = Runner(ur5)  # the dragged target, not the trajectory
    with pytest.raises(bench.BenchmarkError, match=r"expected 3 arm.*target 'drag'"):
        bench.check_running(runner, 3, "with both ghosts")
    runner.submit(cmd.SetTargetSource(bench.TARGET))
    runner.process_pending()
    bench.check_running(runner, 3, "with both ghosts")
    with pytest.raises(bench.BenchmarkError, match="main arm only: expected 1 arm"):
        bench.check_running(runner, 1, "main arm only")


def test_a_frame_the_view_fails_to_show_fails_the_measurement(ur5, monkeypatch):
    server = viser.ViserServer(host="127.0.0.1", port=0, verbose=False)
    demo = Demo(server, Runner(ur5), pause_unwatched=False)
    main_only = Runner(ur5, ghosts=())
    try:
        for runner in (demo.runner, main_only):
            runner.submit(cmd.SetTargetSource(bench.TARGET))
            runner.process_pending()

        def broken(frame):
            raise RuntimeError("scene broke")

        monkeypatch.setattr(demo.scene, "render", broken)
        with pytest.raises(bench.BenchmarkError, match="failed to show"):
            bench.measure(demo, main_only, bench.Settings(rounds=1, block=4, warmup_steps=1))
    finally:
        demo.stop()
        main_only.stop()
        server.stop()
