"""The claims of the "What a singularity is" and "The paper's four case studies" lessons, checked live with
numbers on the steps they describe (headless; the pinv, DLS and filter lessons are in test_lesson_claims.py,
the ellipsoid lesson's in test_teach_ellipsoids.py, the reproduction's offline numbers in test_reproduce.py).

Each step is set up as its "Set up" button does and run; a case runs for its whole duration (at most 20 s).
The bounds leave room around what was measured (given in the comments).
"""

from __future__ import annotations

import numpy as np
import pytest

import robots
from app.session import commands as cmd
from app.session import teach_commands as tc
from app.session.runner import Runner


@pytest.fixture(scope="module")
def lessons():
    runner = Runner(robots.load("ur5"), robot_choices={n: (n, None) for n in robots.available()})
    yield runner
    runner.stop()


def set_up(runner, lesson: str, step: int, seconds: float = 0.5, *changes: object):
    runner.submit(tc.SelectLesson(lesson, step))
    runner.submit(tc.SetUpLessonStep())
    runner.settle()
    for change in changes:
        runner.submit(change)
    return runner.advance(max(1, int(seconds / runner.dt)))


def peaks(frame, seconds: float) -> dict[str, dict[str, float]]:
    """Per arm over the last ``seconds``: peak commanded speed (rad/s), peak and median position error (m),
    median orientation error."""
    h = frame.history
    rows = int(seconds / h.record_period)
    cols = {name: h.column(name) for name in ("speed_commanded", "error_position", "error_orientation")}
    out = {}
    for arm in frame.arms:
        b = h.buffers[arm].last(rows)
        out[arm] = {
            "speed": float(b[:, cols["speed_commanded"]].max()),
            "error": float(b[:, cols["error_position"]].max()),
            "median_error": float(np.median(b[:, cols["error_position"]])),
            "median_orientation": float(np.median(b[:, cols["error_orientation"]])),
        }
    return out


def run_case(runner, step: int, *changes: object):
    set_up(runner, "paper", step, 0.0, *changes)
    seconds = min(float(runner.session.case.setup.duration), 20.0)
    return peaks(runner.advance(int(seconds / runner.dt)), seconds)


# ---------------------------------------------------------------------- What a singularity is
def test_at_the_regular_pose_every_singular_value_is_well_away_from_zero(lessons):
    # the σ_min chart's number (the filter view's table is refreshed at most 10 times a second of the real clock)
    assert set_up(lessons, "singularity", 0).arms["main"].diagnostics.sigma_min > 0.1  # measured 0.22


@pytest.mark.parametrize("step,name", [(1, "elbow"), (2, "wrist"), (3, "shoulder")])
def test_at_each_singular_preset_sigma_min_and_w_are_zero(lessons, step, name):
    frame = set_up(lessons, "singularity", step)
    assert frame.arms["main"].diagnostics.sigma_min < 1e-6, name
    assert frame.arms["main"].diagnostics.manipulability < 1e-6, name


def test_from_the_elbow_singularity_a_target_away_from_the_base_is_out_of_reach(lessons):
    frame = set_up(lessons, "singularity", 1)
    outward = frame.target_position - frame.robot.geometry.shoulder
    target = frame.target_position + 0.05 * outward / np.linalg.norm(outward)
    lessons.submit(cmd.SetTarget(tuple(float(x) for x in target), tuple(float(x) for x in frame.target_wxyz)))
    frame = lessons.advance(int(2.0 / lessons.dt))
    assert frame.arms["main"].diagnostics.error_position > 0.03  # it stays short: 5 cm beyond the stretched arm


def test_the_wrist_singularity_needs_the_orientation_in_the_task(lessons):
    assert set_up(lessons, "singularity", 2).arms["main"].diagnostics.sigma_min < 1e-6
    frame = set_up(lessons, "singularity", 2, 0.3, cmd.UpdateParams.of(task="position"))
    assert (
        frame.arms["main"].diagnostics.sigma_min > 0.1
    )  # "switch the task to position and σ_min recovers": measured 0.26


# ---------------------------------------------------------------------- The paper's four case studies
def test_case1_live_pinv_falls_behind_with_the_largest_error_and_dls_matches_fi_with_speed_spikes(lessons):
    m = run_case(lessons, 0)  # measured: pinv error 0.058 m; FI 0.012 m at 1.5 rad/s; DLS 0.013 m at 7.3 rad/s
    assert m["pinv"]["error"] > 2 * max(m["main"]["error"], m["dls"]["error"])
    assert m["dls"]["error"] < 2 * m["main"]["error"]
    assert m["dls"]["speed"] > 2 * m["main"]["speed"]
    assert m["main"]["speed"] < 3.0  # the FI's peak speed stays about a radian per second


def test_case2_live_pinv_chatters_at_thousands_of_rad_per_s(lessons):
    m = run_case(lessons, 1)  # measured: pinv 6900 rad/s, FI 4.6
    assert m["pinv"]["speed"] > 1000 and m["pinv"]["speed"] > 100 * m["main"]["speed"]


def test_case3_live_the_two_errors_trade_places_with_the_gains(lessons):
    position_first = run_case(lessons, 2, cmd.UpdateParams.of(lambda_p=100.0, lambda_o=10.0))["main"]
    orientation_first = run_case(lessons, 2, cmd.UpdateParams.of(lambda_p=10.0, lambda_o=100.0))["main"]
    # measured: peak position error 0.0004 m against 0.029 m
    assert orientation_first["error"] > 10 * position_first["error"]
    assert orientation_first["median_orientation"] <= position_first["median_orientation"]
