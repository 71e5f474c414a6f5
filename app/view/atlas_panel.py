"""The "Singularity atlas" folder and its board in the 3D view: σ_min over two joints, the arms' paths on it,
and a click on a cell to move there.

The folder: the two joints (listed from 1 along the chain), the cells per axis, *Compute atlas*, the heat map
(yellow: far from singular, dark: near; white: the singular curves) with every displayed arm's path of the
last seconds in its colour and a ring at where it is now. The same picture stands as a board beside the
robot in the 3D view; clicking a cell of the board sends :class:`app.session.teach_commands.MoveToAtlasCell`
(every arm and the target go there). The board's pose is fixed per robot (:func:`board_pose`); the camera
frames it with the robot when an atlas arrives. Reads nothing but frames.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from dataclasses import dataclass
from typing import Any

import numpy as np
import viser

import fi_core as fc
from app.session import teach_commands as tc
from app.session.atlas_watch import DEFAULT_CELLS, DEFAULT_JOINTS, PANEL_MAX_CELLS, AtlasFrame
from app.session.frame import Frame
from app.view import camera
from app.view.bindings import Bindings

PIXELS = 256
"""Side of the picture, px (cells are drawn as blocks of PIXELS // cells pixels)."""
TRAIL_SECONDS = 6.0
"""Seconds of each arm's path drawn on the atlas."""
BOARD_SIZE = 1.0
"""Side of the board in the 3D view, as a fraction of the reach."""


@dataclass(frozen=True)
class BoardPose:
    """Where the board stands: centre (3,), m; ``R_world_board`` (3, 3) whose columns are the picture's right,
    its down and the direction the viewer looks into it (viser draws an image in its x-y plane, y down); side, m."""

    center: np.ndarray
    R_world_board: np.ndarray
    side: float

    def corners(self) -> np.ndarray:
        """(4, 3) corners, m."""
        h = 0.5 * self.side
        right, down = self.R_world_board[:, 0], self.R_world_board[:, 1]
        return np.array([self.center + a * h * right + b * h * down for a in (-1, 1) for b in (-1, 1)])


def board_pose(frame: Frame) -> BoardPose:
    """Beside the robot, facing the default camera: upright for a spatial arm, flat for a planar one."""
    g = frame.robot.geometry
    reach = g.reach
    planar = g.plane_normal is not None
    if planar:  # seen from above (camera.PLANAR_DIRECTION): lying in the plane, right = +x, down = -y
        R = np.array([[1.0, 0.0, 0.0], [0.0, -1.0, 0.0], [0.0, 0.0, -1.0]]).T
        center = g.shoulder + np.array([1.9 * reach, 0.0, 0.0])
    else:
        view = -np.array([camera.SPATIAL_DIRECTION[0], camera.SPATIAL_DIRECTION[1], 0.0])
        forward = view / np.linalg.norm(view)
        down = np.array([0.0, 0.0, -1.0])
        right = np.cross(down, forward)
        R = np.column_stack((right, down, forward))
        center = g.shoulder - 1.3 * reach * right + np.array([0.0, 0.0, 0.1 * reach])
    return BoardPose(center, R, BOARD_SIZE * reach)


def cell_at(pose: BoardPose, shape: tuple[int, int], origin: Any, direction: Any) -> tuple[int, int] | None:
    """(iy, ix) of the atlas cell a click's ray hits on the board, or None (missed, parallel, behind, NaN).

    Args:
        pose: The board.
        shape: (ny, nx) of the atlas.
        origin: (3,) the ray's origin, m (world). direction: (3,) its direction.
    """
    try:
        o, d = np.asarray(origin, dtype=float).reshape(3), np.asarray(direction, dtype=float).reshape(3)
    except (TypeError, ValueError):
        return None
    normal = pose.R_world_board[:, 2]
    denom = float(d @ normal)
    if not (np.all(np.isfinite(o)) and np.all(np.isfinite(d))) or abs(denom) < 1e-12:
        return None
    t = float((pose.center - o) @ normal) / denom
    if t <= 0.0:
        return None
    local = pose.R_world_board.T @ (o + t * d - pose.center)  # x right, y down, in the board's plane
    u, v = local[0] / pose.side + 0.5, local[1] / pose.side + 0.5
    if not (0.0 <= u < 1.0 and 0.0 <= v < 1.0):
        return None
    ny, nx = shape
    return ny - 1 - int(v * ny), int(u * nx)  # row 0 of the picture is the largest y


def picture(frame: Frame, colors: dict[str, tuple[int, int, int]]) -> np.ndarray:
    """(P, P, 3) uint8: the atlas's heat map scaled up, every displayed arm's recent path and where it is now."""
    f = frame.atlas
    atlas = f.atlas
    ny, nx = atlas.sigma_min.shape
    py, px = max(1, PIXELS // ny), max(1, PIXELS // nx)
    image = np.repeat(np.repeat(f.image, py, axis=0), px, axis=1)
    jx, jy = atlas.joints
    history = frame.history
    columns = [history.column(f"q{jx + 1}"), history.column(f"q{jy + 1}")]
    rows = int(TRAIL_SECONDS / history.record_period)
    for name, arm in frame.arms.items():
        color = np.array(colors[name], dtype=np.uint8)
        path = history.buffers[name].last(rows, every=2)[:, columns]
        for k, (qx, qy) in enumerate((*path, (arm.q[jx], arm.q[jy]))):
            spot = _pixel(atlas, qx, qy, image.shape)
            if spot is None:
                continue
            r, c = spot
            last = k == len(path)
            size = 4 if last else 1
            image[max(r - size, 0) : r + size + 1, max(c - size, 0) : c + size + 1] = (0, 0, 0) if last else color
            if last:
                image[max(r - 2, 0) : r + 3, max(c - 2, 0) : c + 3] = color
    return image


def _pixel(atlas, qx: float, qy: float, shape) -> tuple[int, int] | None:
    """Pixel (row, column) of joint values in the picture, angles wrapped into the atlas's range; None outside."""
    x0, x1, y0, y1 = atlas.x[0], atlas.x[-1], atlas.y[0], atlas.y[-1]
    if not (np.isfinite(qx) and np.isfinite(qy)):
        return None
    # The history holds continuous angles: an atlas over a full turn shows them wrapped into [-π, π).
    if x1 - x0 > 6.28:
        qx = np.mod(qx + np.pi, 2 * np.pi) - np.pi
    if y1 - y0 > 6.28:
        qy = np.mod(qy + np.pi, 2 * np.pi) - np.pi
    u, v = (qx - x0) / (x1 - x0), (qy - y0) / (y1 - y0)
    if not (0.0 <= u <= 1.0 and 0.0 <= v <= 1.0):
        return None
    h, w = shape[:2]
    return min(int((1.0 - v) * h), h - 1), min(int(u * w), w - 1)


def _joint_labels(names: tuple[str, ...]) -> tuple[str, ...]:
    return tuple(f"{i + 1} {name}" for i, name in enumerate(names))


class AtlasPanel:
    """The Singularity atlas folder, and the board in the 3D view.

    Args:
        server: The viser server.
        bindings: The panel's bindings (the button sends ``ComputeAtlas``; the board's clicks go through
            ``bindings.submit``).
        frame: The first frame.
        colors: Arm name -> RGB (the scene's).
    """

    def __init__(
        self, server: viser.ViserServer, bindings: Bindings, frame: Frame, colors: dict[str, tuple[int, int, int]]
    ) -> None:
        self.server = server
        self.colors = colors
        self.submit: Callable[[Any], int] = bindings.submit
        gui = server.gui
        labels = _joint_labels(frame.robot.joint_names)
        with gui.add_folder("Singularity atlas", expand_by_default=False):
            gui.add_markdown("σ_min of the task Jacobian over two joints, the others where the main arm is now.")
            self.gui_x = gui.add_dropdown("joint x", labels, initial_value=labels[DEFAULT_JOINTS[0] % len(labels)])
            self.gui_y = gui.add_dropdown("joint y", labels, initial_value=labels[DEFAULT_JOINTS[1] % len(labels)])
            self.gui_cells = gui.add_number("cells per axis", DEFAULT_CELLS, min=2, max=PANEL_MAX_CELLS, step=1)
            self.gui_compute = bindings.bind_button(
                gui.add_button("Compute atlas", icon=viser.Icon.MAP), functools.partial(AtlasPanel._command, self)
            )
            self.gui_text = gui.add_markdown("")
            self.gui_image = gui.add_image(np.zeros((2, 2, 3), dtype=np.uint8), format="png", visible=False)
            self.gui_hint = gui.add_markdown(
                "_Click a cell of the board beside the robot in the 3D view: every arm goes there._", visible=False
            )
        self.board: Any = None
        self.pose: BoardPose | None = None
        self._robot: object | None = None
        self._version = -1
        self._picture: np.ndarray | None = None
        self._atlas: AtlasFrame | None = None
        """The atlas shown (the board's clicks read its grid)."""

    def _command(self) -> tc.ComputeAtlas:
        labels = list(self.gui_x.options)
        x = labels.index(self.gui_x.value) if self.gui_x.value in labels else -1
        y = labels.index(self.gui_y.value) if self.gui_y.value in labels else -1
        cells = self.gui_cells.value
        return tc.ComputeAtlas((x, y), cells, cells)

    # ------------------------------------------------------------------ the board (browser clicks)
    def on_board_click(self, event: Any) -> None:
        """A click on the board: the cell under it, as a command (a click off the grid sends nothing)."""
        f, pose = self._atlas, self.pose
        if f is None or pose is None:
            return
        cell = cell_at(pose, f.atlas.sigma_min.shape, event.ray_origin, event.ray_direction)
        if cell is not None:
            self.submit(tc.MoveToAtlasCell(cell))

    def _show_board(self, frame: Frame, image: np.ndarray) -> None:
        if self.board is None:
            self.pose = board_pose(frame)
            self.board = self.server.scene.add_image(
                "/atlas_board", image, self.pose.side, self.pose.side, format="png",
                wxyz=fc.quaternion.from_matrix(self.pose.R_world_board), position=self.pose.center,
                cast_shadow=False, receive_shadow=False,
            )  # fmt: skip
            self.board.on_click(self.on_board_click)
        else:
            self.board.image = image
            self.board.visible = True

    def _frame_camera(self, frame: Frame) -> None:
        """Every browser's camera on the robot and the board."""
        points = np.vstack((frame.bounds(), self.pose.corners()))
        position, look_at = camera.framing(points, frame.robot.geometry.plane_normal is not None)
        for client in self.server.get_clients().values():
            with client.atomic():
                client.camera.position = tuple(position)
                client.camera.look_at = tuple(look_at)

    # ------------------------------------------------------------------ refresh (render thread)
    def refresh(self, frame: Frame) -> None:
        """Follow the robot, show a new atlas, redraw the paths when they moved."""
        if frame.robot is not self._robot:
            labels = _joint_labels(frame.robot.joint_names)
            self.gui_x.options, self.gui_y.options = labels, labels
            self.gui_x.value = labels[DEFAULT_JOINTS[0] % len(labels)]
            self.gui_y.value = labels[DEFAULT_JOINTS[1] % len(labels)]
            if self.board is not None:  # the board's place depends on the robot
                self.board.remove()
                self.board = None
            self._robot = frame.robot
        f = frame.atlas
        self._atlas = f
        if f is None:
            if self._version != -1:
                self.gui_image.visible = self.gui_hint.visible = False
                self.gui_text.content = ""
                if self.board is not None:
                    self.board.visible = False
                self._version = -1
            return
        image = picture(frame, self.colors)
        if self._picture is None or image.shape != self._picture.shape or not np.array_equal(image, self._picture):
            self.gui_image.image = image
            self._show_board(frame, image)
            self._picture = image
        if f.version != self._version:
            self.gui_text.content = f.text
            self.gui_image.visible = self.gui_hint.visible = True
            self._frame_camera(frame)
            self._version = f.version
