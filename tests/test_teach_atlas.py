"""The singularity atlas in the demo: computed on request for the main arm, shown in the
panel and on a board in the 3D view with the arms' paths; a click on a cell moves every arm there."""

from __future__ import annotations

import re

import numpy as np
import pytest

import robots
from app.session import commands as cmd
from app.session import teach_commands as tc
from app.session.runner import Runner
from app.view.atlas_panel import PIXELS, board_pose, cell_at, picture
from app.view.scene import COLORS


def test_an_atlas_of_the_main_arm_now(runner):
    runner.submit(cmd.ApplyPreset("wrist singular"))
    runner.submit(tc.ComputeAtlas((3, 4), 20, 21))
    frame = runner.advance(1)
    f = frame.atlas
    assert f is not None and f.robot_version == runner.session.model_version
    assert f.atlas.joints == (3, 4) and f.atlas.sigma_min.shape == (21, 20) and f.image.shape == (21, 20, 3)
    assert f.joint_names == ("wrist_1_joint", "wrist_2_joint")
    np.testing.assert_allclose(f.atlas.q, runner.session.model.presets["wrist singular"])
    assert "q4 wrist_1_joint × q5 wrist_2_joint" in f.text and f.text in frame.notice
    # 21 cells over ±π put a row at q5 = 0: the wrist singularity, marked.
    assert f.atlas.singular[10].all() and np.all(f.image[10] == 255)  # row 10 from the top is y[10] (symmetric)


@pytest.mark.parametrize(
    ("command", "match"),
    [
        (tc.ComputeAtlas((2, 2)), r"atlas joints.*two different joint indices in \[0, 5\]"),
        (tc.ComputeAtlas((0, 9)), r"atlas joints"),
        (tc.ComputeAtlas((0, 1), 1, 64), r"atlas cells=1.*\[2, 128\]"),
        (tc.ComputeAtlas((0, 1), 64, 1000), r"atlas cells=1000"),
        (tc.ComputeAtlas((0, 1), float("nan"), 64), r"atlas cells=nan"),
        (tc.ComputeAtlas((0, 1), "64", 64), r"atlas cells='64'"),
        (tc.MoveToAtlasCell((0, 0)), r"atlas cell.*compute one first"),
    ],
)
def test_bad_atlas_commands_are_refused_and_change_nothing(runner, command, match):
    q = runner.frame.arms["main"].q.copy()
    runner.submit(command)
    frame = runner.advance(1)
    assert frame.notice.startswith("rejected") and re.search(match, frame.notice), frame.notice
    assert frame.atlas is None
    np.testing.assert_allclose(frame.arms["main"].q, q, atol=0.05)


def test_a_cell_moves_every_arm_and_the_target_there(runner):
    runner.submit(tc.ComputeAtlas((1, 2), 16, 16))
    atlas = runner.advance(1).atlas.atlas
    runner.submit(tc.MoveToAtlasCell((4, 11)))
    frame = runner.process_pending()
    q = atlas.configuration(4, 11)
    assert q[1] == atlas.x[11] and q[2] == atlas.y[4]
    for arm in frame.arms.values():
        np.testing.assert_allclose(arm.q, q)
    np.testing.assert_allclose(frame.target_position, frame.ee_position, atol=1e-9)
    assert "atlas cell (iy 4, ix 11)" in frame.notice
    for bad in ((16, 0), (0, -1), (1.5, 2), ("a", 1), None):
        runner.submit(tc.MoveToAtlasCell(bad))
        assert runner.process_pending().notice.startswith("rejected: invalid atlas cell="), bad
        np.testing.assert_allclose(runner.frame.arms["main"].q, q)


def test_a_robot_switch_drops_the_atlas(ur5):
    runner = Runner(ur5, robot_choices={name: (name, None) for name in ("ur5", "planar_3r")})
    try:
        runner.submit(tc.ComputeAtlas((1, 2), 8, 8))
        assert runner.advance(1).atlas is not None
        runner.submit(cmd.SwitchRobot("planar_3r"))
        runner.settle()
        frame = runner.advance(1)
        assert frame.robot.name == "planar_3r" and frame.atlas is None
    finally:
        runner.stop()


def test_a_click_ray_finds_the_cell_it_hits(ur5, planar):
    for model in (ur5, planar):
        frame = Runner(model).frame
        pose = board_pose(frame)
        R = pose.R_world_board
        assert np.allclose(R.T @ R, np.eye(3)) and np.linalg.det(R) == pytest.approx(1.0)
        shape = (13, 7)
        rng = np.random.default_rng(0)
        for _ in range(50):
            iy, ix = int(rng.integers(13)), int(rng.integers(7))
            # The centre of cell (iy, ix): column ix from the left, row iy from the bottom (y grows upwards).
            local = np.array([(ix + 0.5) / 7 - 0.5, 0.5 - (iy + 0.5) / 13, 0.0]) * pose.side
            target = pose.center + R @ local
            origin = target - 3.0 * R[:, 2] + rng.normal(size=3) * 0.1
            assert cell_at(pose, shape, origin, target - origin) == (iy, ix)
        corner = pose.center + R @ (np.array([0.6, 0.0, 0.0]) * pose.side)  # beside the board
        assert cell_at(pose, shape, corner - R[:, 2], R[:, 2]) is None
        assert cell_at(pose, shape, pose.center - R[:, 2], R[:, 0]) is None  # parallel to it
        assert cell_at(pose, shape, pose.center + R[:, 2], R[:, 2]) is None  # pointing away from it
        assert cell_at(pose, shape, [np.nan, 0, 0], R[:, 2]) is None
        assert cell_at(pose, shape, "here", R[:, 2]) is None
    flat = board_pose(Runner(planar).frame).R_world_board[:, 2]
    assert flat @ [0, 0, 1] == pytest.approx(-1.0)  # the planar arm's board lies flat, seen from above


@pytest.fixture
def demo(ur5, make_demo):
    return make_demo(ur5, robots=["ur5", "planar_3r"])


class Click:
    def __init__(self, origin, direction):
        self.ray_origin, self.ray_direction = tuple(origin), tuple(direction)


def test_the_panel_the_board_and_a_click(demo):
    demo.render_once()
    panel = demo.gui.teach.atlas
    assert panel.board is None and not panel.gui_image.visible
    assert panel.gui_x.options[:3] == ("1 shoulder_pan_joint", "2 shoulder_lift_joint", "3 elbow_joint")
    panel.gui_x.value, panel.gui_y.value, panel.gui_cells.value = "2 shoulder_lift_joint", "3 elbow_joint", 32
    demo.runner.submit(panel._command())  # what the Compute button sends
    frame = demo.runner.advance(50)
    assert frame.atlas.atlas.joints == (1, 2) and frame.atlas.atlas.sigma_min.shape == (32, 32)
    demo.render_once()
    assert panel.gui_image.visible and panel.board is not None and panel.board.visible
    image = picture(demo.runner.frame, COLORS)
    assert image.shape == (PIXELS, PIXELS, 3)
    np.testing.assert_array_equal(panel.board.image, image)
    np.testing.assert_array_equal(panel.gui_image.image, image)
    # The main arm's marker sits at the pixel of its (q2, q3): its colour ringed in black.
    q = demo.runner.frame.arms["main"].q
    atlas = frame.atlas.atlas
    col = int((q[1] - atlas.x[0]) / (atlas.x[-1] - atlas.x[0]) * PIXELS)
    row = int((1 - (q[2] - atlas.y[0]) / (atlas.y[-1] - atlas.y[0])) * PIXELS)
    assert tuple(image[row, col]) in {COLORS[n] for n in ("main", "dls", "pinv")}
    assert tuple(image[row - 4, col]) == (0, 0, 0)
    # A click on the board's cell (iy 20, ix 5) moves every arm there.
    pose = panel.pose
    local = np.array([(5 + 0.5) / 32 - 0.5, 0.5 - (20 + 0.5) / 32, 0.0]) * pose.side
    target = pose.center + pose.R_world_board @ local
    origin = target - 2.0 * pose.R_world_board[:, 2]
    panel.on_board_click(Click(origin, target - origin))
    frame = demo.runner.advance(1)
    np.testing.assert_allclose(frame.arms["main"].q, atlas.configuration(20, 5), atol=1e-9)
    panel.on_board_click(Click(origin, pose.R_world_board[:, 0]))  # off the board: nothing sent
    assert demo.runner.process_pending().notice.startswith("moved to atlas cell (iy 20, ix 5)")


def test_the_joint_choices_follow_the_robot(demo):
    demo.render_once()
    demo.runner.submit(tc.ComputeAtlas((1, 2), 8, 8))
    demo.runner.advance(1)
    demo.render_once()
    panel = demo.gui.teach.atlas
    assert panel.board is not None
    demo.runner.submit(cmd.SwitchRobot("planar_3r"))
    demo.runner.settle()
    demo.runner.advance(1)
    demo.render_once()
    assert panel.gui_x.options == ("1 joint1", "2 joint2", "3 joint3")
    assert panel.board is None and not panel.gui_image.visible  # the UR5's atlas is gone with the UR5


def test_every_bundled_robot_gets_an_atlas_in_the_demo():
    for name in ("planar_3r", "panda", "zebra_zero", "puma560"):
        runner = Runner(robots.load(name), ghosts=())
        try:
            runner.submit(tc.ComputeAtlas((0, 1), 8, 8))
            f = runner.advance(1).atlas
            assert f is not None and np.all(np.isfinite(f.atlas.sigma_min)), name
        finally:
            runner.stop()
