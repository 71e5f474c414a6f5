"""Resting: with nothing moving the runner stops stepping and publishing, and any command wakes it.

Driven through the runner's loop body (``Runner.tick``) on a fake clock, 4 ms batches, no sleeping.
"""

from __future__ import annotations

import numpy as np
import pytest
from fake_clock import FakeClock

from app.session import commands as cmd
from app.session import rest
from app.session import teach_commands as tc
from app.session.runner import Runner
from app.view.status import rate_text, status_text


def _run(runner: Runner, clock: FakeClock, seconds: float) -> list[int]:
    """Tick every 4 ms of the clock for ``seconds``; the steps each tick ran."""
    ran = []
    for _ in range(round(seconds / 0.004)):
        clock.now += 0.004
        ran.append(runner.tick())
    return ran


@pytest.fixture
def clocked(ur5):
    clock = FakeClock(100.0)
    r = Runner(ur5, clock=clock)  # both ghosts, the target dragged and on the end-effector: nothing moves
    yield r, clock
    r.stop()


def test_a_still_scene_rests_within_two_seconds_and_then_steps_and_publishes_nothing(clocked):
    runner, clock = clocked
    ran = _run(runner, clock, 2.0)
    frame = runner.frame
    assert frame.resting and sum(ran[-50:]) == 0  # resting for at least the last 0.2 s
    assert 1.0 <= frame.t <= 1.6  # one second of stillness recorded, then the next check (every 0.25 s)
    assert "at rest" in status_text(frame) and "at rest" in rate_text(frame)
    seq, t = frame.seq, frame.t
    assert sum(_run(runner, clock, 30.0)) == 0  # half a minute later
    assert runner.frame.seq == seq and runner.frame.t == t  # no frame to draw, the clock waits


def test_a_drag_wakes_it_without_a_burst_and_the_arm_follows(clocked):
    runner, clock = clocked
    _run(runner, clock, 2.0)
    assert runner.frame.resting
    p = runner.frame.target_position
    runner.submit(cmd.SetTarget((p[0] + 0.05, p[1], p[2]), tuple(runner.frame.target_wxyz)))
    clock.now += 10.0  # a long rest: nothing is owed for it
    first = runner.tick()
    assert first == 0 and not runner.frame.resting
    ran = _run(runner, clock, 1.0)
    assert max(ran) <= 4 and sum(ran) == 1000  # real time from the wake on, no catch-up of the rest
    frame = runner.frame
    moved = np.linalg.norm(np.asarray(frame.ee_position) - np.asarray(p))
    assert moved > 0.04 and not frame.resting


def test_a_change_that_moves_nothing_wakes_it_and_it_rests_again(clocked):
    runner, clock = clocked
    _run(runner, clock, 2.0)
    runner.submit(cmd.UpdateParams.of(gamma=2e4))
    _run(runner, clock, 0.2)
    assert not runner.frame.resting and runner.frame.params.gamma == 2e4
    _run(runner, clock, 2.0)
    assert runner.frame.resting


@pytest.mark.parametrize(
    "command",
    [cmd.SetTargetSource("line through singularity"), tc.SetFilterView(True)],
    ids=["a trajectory", "the filter view open"],
)
def test_it_never_rests_while_something_can_change(clocked, command):
    runner, clock = clocked
    runner.submit(command)
    ran = _run(runner, clock, 3.0)
    assert not runner.frame.resting and sum(ran[-250:]) == 1000  # the last second ran in real time


def test_at_rest_needs_a_full_second_of_history_below_the_speed(clocked):
    runner, _ = clocked
    session = runner.session
    runner.advance(int(0.9 / session.dt))
    assert not rest.at_rest(session)  # under a second recorded
    runner.advance(int(0.3 / session.dt))
    assert rest.at_rest(session)
