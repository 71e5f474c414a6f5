"""The lessons' claims, checked with numbers on the steps they describe (headless).

Each step is set up as its "Set up" button does, run for 8 s of simulated time (one period of the line at
speed 1), and its claim is checked on the last 8 s of the history: peak commanded joint speed, peak and
median position error of the arms the step shows. The bounds leave room (2x, not the measured 4-400x).
"""

from __future__ import annotations

import numpy as np
import pytest

import robots
from app.session import teach_commands as tc
from app.session.runner import Runner

SECONDS = 8.0


@pytest.fixture(scope="module")
def measured():
    """(lesson, step) -> {arm: (peak speed rad/s, peak error m, median error m)}, run once per step."""
    runner = Runner(robots.load("ur5"), robot_choices={n: (n, None) for n in robots.available()})
    cache = {}

    def measure(lesson: str, step: int) -> dict[str, tuple[float, float, float]]:
        if (lesson, step) not in cache:
            runner.submit(tc.SelectLesson(lesson, step))
            runner.submit(tc.SetUpLessonStep())
            runner.settle()
            frame = runner.advance(int(SECONDS / runner.dt))
            h = frame.history
            rows = int(SECONDS / h.record_period)
            speed, error = h.column("speed_commanded"), h.column("error_position")
            cache[(lesson, step)] = {
                a: (float(b[:, speed].max()), float(b[:, error].max()), float(np.median(b[:, error])))
                for a in frame.arms
                for b in [h.buffers[a].last(rows)]
            }
        return cache[(lesson, step)]

    yield measure
    runner.stop()


def test_pinv_swings_while_fi_asks_far_less_and_recovers(measured):
    m = measured("pinv", 0)  # FI main, pinv ghost
    assert m["pinv"][0] > 100 * m["main"][0]  # "thousands of rad/s ... a few hundred times less"
    assert m["pinv"][0] > 1000.0
    assert 0.05 < m["main"][1] < 0.3  # "a brief error ... up to about 0.2 m"
    assert m["main"][2] < 0.01  # "makes it up": small most of the time


def test_dls_damps_near_the_singularity_its_speed_bounded_its_error_larger(measured):
    m = measured("dls", 0)  # DLS main, FI and pinv ghosts
    assert m["main"][0] < 0.05 * m["pinv"][0]
    assert m["main"][1] > m["fi"][1]


def test_a_threshold_too_small_spikes_the_speed(measured):
    m = measured("dls", 1)  # DLS main with w0 = 1e-4, FI ghost
    assert m["main"][0] > 50 * m["fi"][0]


def test_a_threshold_too_large_keeps_speeds_low_and_doubles_the_typical_error(measured):
    m = measured("dls", 2)  # DLS main with w0 = 0.05, FI ghost
    assert m["main"][0] < 0.5 * m["fi"][0]  # "several times less than the FI ghost's peak"
    assert m["main"][0] < 10.0  # "a few rad/s"
    assert m["main"][2] > 1.5 * m["fi"][2]  # "about twice the FI's"


def test_a_slow_filter_is_smoother_and_tracks_worse(measured):
    slow, default = measured("filtering", 1), measured("filtering", 0)
    assert slow["main"][0] < 0.5 * default["main"][0]
    assert slow["main"][2] > 3 * default["main"][2]


def test_a_fast_filter_behaves_more_like_pinv_speeds_included(measured):
    fast, default = measured("filtering", 2), measured("filtering", 0)
    assert fast["main"][0] > 2 * default["main"][0]
    assert fast["main"][0] > 10 * measured("filtering", 1)["main"][0]  # the slow and fast steps differ
