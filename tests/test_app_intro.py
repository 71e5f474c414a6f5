"""The first minute (issue 22, item 4): the first screen plays the line through a singularity under a caption
that says what to watch and why, until the user touches anything; a singular preset says which way to drag.

Headless: the runner is stepped by the test (60 s of simulated time are 60 s at RTF 1 in a browser); the
caption is the status line the view shows, read from the frame as the page gets it.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

from app.session import commands as cmd
from app.session import teach_commands as tc
from app.session.runner import Runner
from app.view.status import status_text

SECONDS = 60.0


@pytest.fixture
def intro_runner(ur5):
    r = Runner(ur5, ghosts=("dls", "pinv"))
    r.submit(tc.StartIntro())
    r.process_pending()
    yield r
    r.stop()


def peak_speeds(frame, seconds: float) -> dict[str, float]:
    h = frame.history
    rows, col = int(seconds / h.record_period), h.column("speed_commanded")
    return {arm: float(h.buffers[arm].last(rows)[:, col].max()) for arm in frame.arms}


def test_the_server_starts_with_the_intro_unless_a_scenario_is_given(start_demo):
    _, demo = start_demo()
    frame = demo.runner.process_pending()
    assert frame.intro and frame.target_source == "line through singularity"
    _, plain = start_demo("--scenario", "drag")
    frame = plain.runner.process_pending()
    assert not frame.intro and frame.target_source == "drag"
    assert "Watch:" not in status_text(frame)


def test_within_a_minute_pinv_asks_ten_times_fi_s_speed_and_the_caption_says_so_and_why(intro_runner):
    r = intro_runner
    seen = None
    for _ in range(int(SECONDS / 0.5)):
        frame = r.advance(int(0.5 / r.dt))
        text = status_text(frame)
        match = re.search(r"pinv \(red\) asks ([\d,]+)× FI's joint speed", text)
        if match:
            seen = (frame.t, float(match.group(1).replace(",", "")), text)
            break
    assert seen is not None, status_text(frame)
    t, ratio, text = seen
    peaks = peak_speeds(frame, 8.0)  # the history itself, not the caption's arithmetic
    assert ratio >= 10 and peaks["pinv"] >= 10 * peaks["main"], (ratio, peaks)
    assert "inverts the lost direction" in text and "Drag the ball to take over" in text
    assert frame.intro and t <= SECONDS


@pytest.mark.parametrize(
    "command",
    [
        cmd.UpdateParams.of(gamma=100.0),
        cmd.SetTarget((0.3, 0.1, 0.4), (1.0, 0.0, 0.0, 0.0)),
        cmd.SetGhost("dls", False),
    ],
    ids=["a slider", "a drag", "a ghost"],
)
def test_the_user_s_first_command_ends_the_caption(intro_runner, command):
    r = intro_runner
    r.submit(cmd.SetIdle(True))  # a browser leaving and coming back is not the user touching anything
    r.submit(cmd.SetIdle(False))
    assert r.advance(10).intro
    r.submit(command)
    frame = r.advance(10)
    assert not frame.intro and "Watch:" not in status_text(frame)
    dragged = isinstance(command, cmd.SetTarget)
    assert frame.target_source == ("drag" if dragged else "line through singularity")  # the rest keeps playing


@pytest.mark.parametrize("preset", ["shoulder singular", "elbow singular"])
def test_a_singular_preset_shows_the_lost_direction_and_a_drag_along_it_parts_pinv_from_fi(ur5, preset):
    r = Runner(ur5, ghosts=("dls", "pinv"))
    try:
        r.submit(cmd.ApplyPreset(preset))
        frame = r.advance(40)
        assert frame.filter_open and frame.filter is not None and "orange arrow" in frame.notice
        arrow = frame.filter.arrow_vector
        assert np.linalg.norm(arrow) > 0.05 * frame.robot.geometry.reach
        # the user drags the ball 10 cm along the arrow, a centimetre every 50 ms
        start, direction, wxyz = frame.filter.arrow_start, arrow / np.linalg.norm(arrow), tuple(frame.target_wxyz)
        for k in range(1, 11):
            r.submit(cmd.SetTarget(tuple(start + 0.01 * k * direction), wxyz))
            r.advance(int(0.05 / r.dt))
        frame = r.advance(int(2.0 / r.dt))
        peaks = peak_speeds(frame, 3.0)
        assert peaks["pinv"] >= 10 * peaks["main"], peaks
    finally:
        r.stop()


def test_a_regular_preset_says_nothing_about_arrows(ur5):
    r = Runner(ur5)
    try:
        r.submit(cmd.ApplyPreset("home"))
        frame = r.advance(5)
        assert not frame.filter_open and (frame.notice is None or "arrow" not in frame.notice)
    finally:
        r.stop()


def test_a_singular_preset_without_the_pinv_ghost_says_to_turn_it_on(ur5):
    r = Runner(ur5, ghosts=())
    try:
        r.submit(cmd.ApplyPreset("shoulder singular"))
        assert "turn on the pinv ghost" in r.advance(5).notice
        r.submit(cmd.SetGhost("pinv", True))
        r.submit(cmd.ApplyPreset("shoulder singular"))
        assert "watch pinv (red) swing" in r.advance(5).notice
    finally:
        r.stop()
