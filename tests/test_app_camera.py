"""The camera (issue 22, item 3): every path that changes the robot, case, lesson step, preset or trajectory
frames the robot, the target with its gizmo, where the target goes and (when on) the obstacle and the arrow,
inside the part of the canvas the status panel leaves visible."""

from __future__ import annotations

import numpy as np
import pytest

from app.session import commands as cmd
from app.session import teach_commands as tc
from app.session.frame import GIZMO_ROOM
from app.view import camera


def image(points, position, look_at, aspect, fov):
    """(k, 2) pinhole image coordinates in [-1, 1] x [-1, 1] for what is on the canvas (viser's camera, z up)."""
    forward = (look_at - position) / np.linalg.norm(look_at - position)
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(right, forward)
    rel = points - position
    depth = rel @ forward
    assert np.all(depth > 0), "a point behind the camera"
    t = np.tan(fov / 2)
    return np.c_[(rel @ right) / depth / (t * aspect), (rel @ up) / depth / t]


def assert_framed(points, position, look_at, aspect=camera.ASPECT, fov=camera.FOV, covered=camera.COVERED, tight=True):
    """Every point on the visible canvas; with ``tight``, the points fill most of it on one axis."""
    uv = image(points, position, look_at, aspect, fov)
    assert np.all(np.abs(uv[:, 0]) <= 1.0) and np.all(uv[:, 1] <= 1.0), uv
    assert np.all(uv[:, 1] >= -1.0 + 2.0 * covered), "under the status panel"
    if not tight:
        return
    fill = max(np.ptp(uv[:, 0]) / 2.0, np.ptp(uv[:, 1]) / (2.0 - 2.0 * covered))
    assert fill >= 0.8, f"a speck: {fill:.2f} of the visible canvas"


@pytest.mark.parametrize("seed", range(20))
def test_framing_fits_any_cloud_tightly_above_the_status_panel(seed):
    rng = np.random.default_rng(seed)
    points = rng.normal(size=(int(rng.integers(2, 40)), 3)) * rng.uniform(0.05, 2.0, size=3) + rng.normal(size=3)
    aspect, fov, covered = rng.uniform(0.4, 2.5), np.deg2rad(rng.uniform(40, 90)), rng.uniform(0.0, 0.4)
    planar = bool(seed % 2)
    position, look_at = camera.framing(points, planar, aspect, fov, covered)
    assert_framed(points, position, look_at, aspect, fov, covered)


def test_framing_ignores_non_finite_points_and_bad_canvas_reports():
    points = np.array([[0.0, 0.0, 0.0], [0.5, 0.2, 0.8], [np.nan, 0.0, 1.0], [np.inf, 0.0, 0.0]])
    position, look_at = camera.framing(points, False, aspect=float("nan"), fov=float("inf"), covered=float("nan"))
    assert np.all(np.isfinite(position)) and np.all(np.isfinite(look_at))
    assert_framed(points[:2], position, look_at)


PATHS = [
    ("robot", (cmd.SwitchRobot("zebra_zero"),)),
    ("case from the Target dropdown", (cmd.SetTargetSource("case1"),)),
    ("case 4 (obstacle)", (cmd.LoadCase("case4"),)),
    ("preset", (cmd.ApplyPreset("shoulder singular"),)),
    ("trajectory", (cmd.SetTargetSource("line through singularity"),)),
    ("lesson step", (tc.SelectLesson("singularity", 1), tc.SetUpLessonStep())),
]


@pytest.mark.parametrize("what,commands", PATHS, ids=[p[0] for p in PATHS])
def test_every_path_frames_robot_gizmo_path_obstacle_and_arrow(make_demo, ur5, what, commands):
    import robots

    demo = make_demo(robots.shared("ur5"), robots=["ur5", "zebra_zero"])
    demo.render_once(True)
    before = demo.runner.frame.view_version
    for c in commands:
        demo.runner.submit(c)
    frame = demo.runner.settle()
    demo.render_once(True)
    assert frame.view_version > before, what
    position = np.array(demo.server.initial_camera.position)
    look_at = np.array(demo.server.initial_camera.look_at)
    points = frame.bounds()
    assert_framed(points, position, look_at)
    reach = frame.robot.geometry.reach
    gizmo_tip = frame.target_position + np.array([0.0, 0.0, GIZMO_ROOM * reach])
    assert np.min(np.linalg.norm(points - gizmo_tip, axis=1)) < 1e-9  # the gizmo, not only the ball
    links = frame.robot.chain.forward(frame.arms["main"].q).T_world_link[:, :3, 3]
    assert_framed(links, position, look_at, tight=False)
    if frame.target_source not in ("drag",):
        assert frame.view_path is not None and len(frame.view_path) > 1
        assert_framed(frame.view_path, position, look_at, tight=False)  # where the target goes, not only where it is
    if frame.obstacle.enabled:
        assert_framed(frame.obstacle.center[None], position, look_at, tight=False)
    if frame.filter_open:
        assert np.min(np.linalg.norm(points - frame.ee_position, axis=1)) <= 0.5 * reach


def test_the_line_frames_every_arm_all_along_it(runner):
    # the FI reaches the far end of the line over the top, pinv by turning the base half a turn: the camera
    # framed at the start sees every arm's links over a whole period
    runner.submit(cmd.SetTargetSource("line through singularity"))
    frame = runner.advance(2)
    position, look_at = camera.framing(frame.bounds(), False)
    links = []
    for _ in range(16):
        frame = runner.advance(int(0.5 / runner.dt))
        for arm in frame.arms.values():
            links.append(frame.robot.chain.forward(arm.q).T_world_link[:, :3, 3])
    assert_framed(np.vstack(links), position, look_at, tight=False)
