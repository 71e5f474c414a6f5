"""The 3D scene: draws :class:`app.session.frame.Frame` objects into viser, and owns the two gizmos.

What the user sees:

* the robot (its URDF meshes, :mod:`app.view.robot_view`) and its end-effector frame;
* ghost robots driven by the other methods from the same target (FI teal, DLS orange, pinv red; never
  the main arm's own method), hidden while they coincide with the main arm and fading in as they part (a
  hidden ghost is not posed: no messages for what does not show);
* the target: a transform gizmo with a yellow ball (rotation rings hidden in the position-only task);
* trails of the end-effector (blue; ghosts in their colours) and of the reference (yellow), last 3 s;
* the obstacle (while avoidance is on): a semi-transparent ellipsoid with the semi-axes ``radii`` along the
  columns of R_f (the level set f = alpha/e of eq. 36), its own gizmo (position = mu, rotation = R_f), and
  the control points where f is evaluated;
* the manipulability ellipsoid at the end-effector (toggle): the image of the unit ball of joint speeds by
  the position Jacobian, scaled by ``ELLIPSOID_SCALE``; it flattens at a singularity.

The scene reads nothing but the frames it is given; the gizmos' handlers turn a drag into a command and
hand it to ``submit``. Every update of one frame happens inside ``server.atomic()``. Nothing non-finite is
ever sent: a frame with a non-finite number is skipped.
"""

from __future__ import annotations

import logging
from collections.abc import Callable
from typing import Any, NamedTuple

import numpy as np
import viser

import fi_core as fc
from app.session.arms import GHOST_METHODS
from app.session.frame import Frame
from app.view import camera, handlers
from app.view.ellipsoid_panel import MethodEllipsoids
from app.view.filter_panel import FilterArrow
from app.view.robot_view import RobotView

logger = logging.getLogger(__name__)

COLORS = {
    "main": (0x1C, 0x7E, 0xD6),
    "fi": (0x12, 0xB8, 0x86),
    "dls": (0xF0, 0x8C, 0x00),
    "pinv": (0xE0, 0x31, 0x31),
    # Yellow, not green: the gizmo's own arrows and rings are red, green and blue.
    "target": (0xFF, 0xD4, 0x3B),
    "obstacle": (0x86, 0x2E, 0x9C),
}
"""RGB colour of each arm and marker (the plots use the same)."""
STATUS_COVER_PX = 225
"""Height of the canvas's bottom strip that the floating status panel covers, px (``app.view.panel``: 205 px
high, 8 px from the bottom, and a little room): the camera frames the scene above it."""
TRAIL_SECONDS = 3.0
ELLIPSOID_SCALE = 0.25
"""Manipulability ellipsoid: semi-axis = sigma_i x this (rad): the end-effector displacement for 0.25 rad."""


def finite(*arrays: Any) -> bool:
    return all(np.all(np.isfinite(np.asarray(a, dtype=float))) for a in arrays)


def _segments(points: np.ndarray) -> np.ndarray:
    """(N, 3) polyline -> (N-1, 2, 3) segments."""
    return np.stack((points[:-1], points[1:]), axis=1)


def _differs(shown: Any, wanted: np.ndarray) -> bool:
    shown = np.asarray(shown, dtype=float)
    return shown.shape != wanted.shape or not np.allclose(shown, wanted, rtol=0.0, atol=1e-9)


class Sent(NamedTuple):
    """The last command a gizmo's callback sent: its ticket and the pose it carried (None before any)."""

    ticket: int
    position: tuple[float, ...] | None
    wxyz: tuple[float, ...] | None


def _settled(gizmo: Any, sent: Sent, drawn: tuple[np.ndarray, np.ndarray] | None, applied: int,
             position: np.ndarray, wxyz: np.ndarray) -> bool:  # fmt: skip
    """Whether a gizmo should be put back on the pose in force: the last command its callback sent was applied
    (or rejected) and the gizmo shows another pose.

    Not while a browser's move is on its way: viser stores the pose of a gizmo message before it runs the
    callback on its thread pool, so a gizmo that shows neither what its callback last sent nor what the scene
    last drew holds a move whose command is not queued yet. Putting it back then made the callback read, and
    send, the old pose: the drag was lost (``benchmarks/drag_latency.py`` lost 1 drag in 40).
    """
    shown_p, shown_q = np.asarray(gizmo.position, dtype=float), np.asarray(gizmo.wxyz, dtype=float)
    if applied < sent.ticket or not (_differs(shown_p, position) or _differs(shown_q, wxyz)):
        return False
    was_sent = sent.position is not None and not (
        _differs(shown_p, np.asarray(sent.position)) or _differs(shown_q, np.asarray(sent.wxyz))
    )
    was_drawn = drawn is not None and not (_differs(shown_p, drawn[0]) or _differs(shown_q, drawn[1]))
    return was_sent or was_drawn


class Scene:
    """Everything in the 3D view; :meth:`render` shows a frame.

    Args:
        server: The viser server (all browsers share this scene).
        submit: Queues a command and returns its ticket (``Runner.submit``).
    """

    def __init__(self, server: viser.ViserServer, submit: Callable[[Any], int]) -> None:
        self.server = server
        self.submit = submit
        self.show_ellipsoid = True
        self.show_trails = True
        self.robots: dict[str, RobotView] = {}
        self.last_frame: Frame | None = None
        self._nodes: list[Any] = []
        self._robot: object | None = None
        self._view_version = -1
        self._renders = 0
        server.scene.set_up_direction("+z")

    # ------------------------------------------------------------------ building
    def build(self, frame: Frame) -> None:
        """(Re)create every node for the frame's robot (at start and after a robot switch)."""
        for node in [*self.robots.values(), *self._nodes]:
            node.remove()
        robot = frame.robot
        reach = robot.geometry.reach
        scene = self.server.scene
        self.reach = reach
        grid = scene.add_grid(
            "/grid", width=4 * reach, height=4 * reach, cell_size=reach / 8, section_size=reach / 2, plane="xy"
        )
        self.robots = {"main": RobotView(self.server, robot.model, "/robot", None)}
        for ghost in GHOST_METHODS:
            self.robots[ghost] = RobotView(self.server, robot.model, f"/ghost_{ghost}", COLORS[ghost])
        self._build_markers(0.12 * reach)
        self.filter_arrow = FilterArrow(self.server, 0.12 * reach)
        self._nodes = [grid, self.ee_frame, self.target, self.obstacle, self.control_points, self.ellipsoid]
        self._nodes.append(self.filter_arrow)
        self.method_ellipsoids = MethodEllipsoids(self.server, reach, COLORS)
        self._nodes.append(self.method_ellipsoids)
        self._nodes += list(self.trails.values())
        self._robot = robot
        self._trail_sent: dict[str, np.ndarray] = {}
        self._ellipsoid_q: np.ndarray | None = None
        self._target_version = -1
        self._target_sent = Sent(0, None, None)
        self._target_drawn: tuple[np.ndarray, np.ndarray] | None = None
        self._obstacle_version = -1
        self._obstacle_sent = Sent(0, None, None)
        self._obstacle_drawn: tuple[np.ndarray, np.ndarray] | None = None
        self._task: str | None = None
        self._obstacle_shown: bool | None = None

    def _build_markers(self, s: float) -> None:
        scene = self.server.scene
        self.ee_frame = scene.add_frame("/ee", axes_length=s, axes_radius=s / 25, origin_radius=s / 12)
        self.target = scene.add_transform_controls(
            "/target", scale=2.5 * s, line_width=3.0, depth_test=False, opacity=0.9
        )
        self.target.on_update(self.on_target_gizmo)
        # The target sits on the end effector: a ball of s / 5 hid inside the tool flange (8 yellow pixels at the
        # UR5's home pose); a larger, flat-shaded one shows around it.
        scene.add_icosphere("/target/ball", radius=s / 3, color=COLORS["target"], subdivisions=2, material="toon3",
                            cast_shadow=False)  # fmt: skip

        self.obstacle = scene.add_transform_controls(
            "/obstacle", scale=2.1 * s, line_width=2.5, depth_test=False, opacity=0.8, visible=False
        )
        self.obstacle.on_update(self.on_obstacle_gizmo)
        self.obstacle_shape = scene.add_icosphere(
            "/obstacle/ellipsoid", radius=1.0, color=COLORS["obstacle"], subdivisions=3, opacity=0.3,
            cast_shadow=False, receive_shadow=False,
        )  # fmt: skip
        self.control_points = scene.add_point_cloud(
            "/control_points", points=np.zeros((1, 3)), colors=COLORS["obstacle"], point_size=s / 4,
            point_shape="circle", visible=False,
        )  # fmt: skip
        self.ellipsoid = scene.add_icosphere(
            "/manipulability", radius=1.0, color=(0x74, 0xC0, 0xFC), subdivisions=3, opacity=0.25,
            cast_shadow=False, receive_shadow=False,
        )  # fmt: skip
        self.trails = {
            name: scene.add_line_segments(
                f"/trails/{name}", np.zeros((1, 2, 3)), COLORS[name], thickness=s / (12 if name == "main" else 20)
            )
            for name in ("main", *GHOST_METHODS, "target")
        }

    def invalidate(self) -> None:
        """Rebuild every node at the next frame (after a frame failed to show)."""
        self._robot = None

    # ------------------------------------------------------------------ camera
    def frame_view(self, frame: Frame | None = None) -> None:
        """Point every browser's camera (and late joiners') at the robot, the target and the obstacle.

        Each browser is framed for its own canvas (its shape, its field of view, the strip the status panel
        covers); a browser that has not reported its canvas yet, and late joiners, get the default framing.
        """
        frame = frame or self.last_frame
        if frame is None:
            return
        points, planar = frame.bounds(), frame.robot.geometry.plane_normal is not None
        position, look_at = camera.framing(points, planar)
        self.server.initial_camera.position = tuple(position)
        self.server.initial_camera.look_at = tuple(look_at)
        self.server.initial_camera.up = (0.0, 0.0, 1.0)
        for client in self.server.get_clients().values():
            try:
                cam = client.camera
                shape = (cam.aspect, cam.fov, STATUS_COVER_PX / max(cam.image_height, 1))
            except AssertionError:  # no camera message from this browser yet (viser asserts): the default
                shape = None
            p, at = (position, look_at) if shape is None else camera.framing(points, planar, *shape)
            with client.atomic():
                client.camera.position = tuple(p)
                client.camera.look_at = tuple(at)
                client.camera.up_direction = (0.0, 0.0, 1.0)

    # ------------------------------------------------------------------ gizmo callbacks (browser only)
    def on_target_gizmo(self, event: viser.TransformControlsEvent) -> None:
        command = handlers.target_moved(event.target.position, event.target.wxyz)
        self._target_sent = Sent(self.submit(command), command.position, command.wxyz)

    def on_obstacle_gizmo(self, event: viser.TransformControlsEvent) -> None:
        command = handlers.obstacle_moved(event.target.position, event.target.wxyz)
        self._obstacle_sent = Sent(self.submit(command), command.position, command.wxyz)

    # ------------------------------------------------------------------ rendering
    def rebuilds_for(self, frame: Frame) -> bool:
        """Whether showing ``frame`` sends a robot's meshes (another robot than the one shown): slow."""
        return self._robot is None or frame.robot.model is not self._robot.model

    def render(self, frame: Frame) -> bool:
        """Show a frame; returns False (and sends nothing) if it holds a non-finite number."""
        arrays = [arm.q for arm in frame.arms.values()]
        arrays += [frame.ee_position, frame.target_position, frame.target_wxyz, frame.obstacle.points]
        if not finite(*arrays):
            logger.error("frame %d holds a non-finite value: not rendered", frame.seq)
            return False
        if self.rebuilds_for(frame):  # another robot (or another runner's): rebuild
            self.build(frame)
        elif frame.robot is not self._robot:
            self._robot = frame.robot  # the same robot installed again (Restore defaults): its meshes stay
        trails = self._trail_points(frame) if self.show_trails else None
        with self.server.atomic():
            for name, view in self.robots.items():
                arm = frame.arms.get(name)
                view.set_visible(arm is not None)
                if arm is None:
                    continue
                if name != "main":
                    view.fade(arm.separation)
                if name == "main" or view.opacity > 0.0:  # a hidden ghost is posed once it shows: 2n messages less
                    view.update(arm.q)
            self.ee_frame.position = frame.ee_position
            self.ee_frame.wxyz = frame.ee_wxyz
            self._render_target(frame)
            self._render_obstacle(frame)
            self._render_ellipsoid(frame)
            self.filter_arrow.render(frame.filter)
            self.method_ellipsoids.render(frame.ellipsoids)
            if trails is not None:
                self._render_trails(frame, trails)
            elif not self.show_trails:
                for trail in self.trails.values():
                    trail.visible = False
        self.last_frame = frame
        if frame.view_version != self._view_version:
            self._view_version = frame.view_version
            self.frame_view(frame)
        self._renders += 1
        return True

    def _render_target(self, frame: Frame) -> None:
        task = frame.params.task
        if task != self._task:
            self.target.disable_rotations = task == "position"
            self._task = task
        # While dragging, the browser owns the gizmo. The session moves it when it moves the target itself,
        # when a trajectory drives it, and once a drag's command was applied (or rejected) the gizmo shows
        # the target in force.
        settled = _settled(self.target, self._target_sent, self._target_drawn, frame.applied,
                           frame.target_position, frame.target_wxyz)  # fmt: skip
        if frame.target_source != "drag" or frame.target_version != self._target_version or settled:
            self.target.position = frame.target_position
            self.target.wxyz = frame.target_wxyz
            self._target_drawn = (self.target.position.copy(), self.target.wxyz.copy())
            self._target_version = frame.target_version

    def _render_obstacle(self, frame: Frame) -> None:
        o = frame.obstacle
        if o.enabled != self._obstacle_shown:
            self.obstacle.visible = o.enabled
            self.control_points.visible = o.enabled
            self._obstacle_shown = o.enabled
        settled = _settled(self.obstacle, self._obstacle_sent, self._obstacle_drawn, frame.applied, o.center, o.wxyz)
        if o.version != self._obstacle_version or settled:
            self.obstacle.position = o.center
            self.obstacle.wxyz = o.wxyz
            self._obstacle_drawn = (self.obstacle.position.copy(), self.obstacle.wxyz.copy())
            self._obstacle_version = o.version
        if o.enabled:
            self.obstacle_shape.scale = tuple(float(r) for r in o.radii)
            if len(o.points):
                self.control_points.points = o.points.astype(np.float32)

    def _render_ellipsoid(self, frame: Frame) -> None:
        shown = self.show_ellipsoid and frame.ellipsoids is None  # the per-method view draws its own
        self.ellipsoid.visible = shown
        q = frame.arms["main"].q
        if not shown or (self._ellipsoid_q is not None and not _differs(q, self._ellipsoid_q)):
            return
        self._ellipsoid_q = q
        scale, wxyz = manipulability_ellipsoid(frame, self.reach)
        self.ellipsoid.position = frame.ee_position
        self.ellipsoid.wxyz = wxyz
        self.ellipsoid.scale = scale

    def _trail_points(self, frame: Frame) -> dict[str, np.ndarray]:
        history = frame.history
        rows = int(TRAIL_SECONDS / history.record_period)
        ee = [history.column(c) for c in ("ee_x", "ee_y", "ee_z")]
        tg = [history.column(c) for c in ("target_x", "target_y", "target_z")]
        data = history.buffers["main"].last(rows, every=2)
        out = {"main": data[:, ee], "target": data[:, tg]}
        for ghost in GHOST_METHODS:
            out[ghost] = history.buffers[ghost].last(rows, every=2)[:, ee]
        return out

    def _render_trails(self, frame: Frame, trails: dict[str, np.ndarray]) -> None:
        for name, trail in self.trails.items():
            points = trails[name]
            active = name in ("main", "target") or name in frame.ghosts
            ok = active and len(points) >= 2 and finite(points) and np.all(np.abs(points) < 1e6)
            trail.visible = bool(ok)
            last = self._trail_sent.get(name)
            if ok and (last is None or _differs(last, points)):
                trail.points = _segments(points).astype(np.float32)  # only when it moved: an idle scene is quiet
                self._trail_sent[name] = points


def manipulability_ellipsoid(frame: Frame, reach: float) -> tuple[tuple[float, float, float], np.ndarray]:
    """Semi-axes (3,) and orientation wxyz of the main arm's velocity ellipsoid at its end-effector.

    The ellipsoid is ``{J_p u : ||u|| <= ELLIPSOID_SCALE}`` for the position Jacobian J_p over the unlocked
    joints (from the frame's own chain, in metres): its axes are the left singular vectors of J_p, its
    semi-axes the singular values times the scale. A floor of 0.2 % of the reach keeps a degenerate axis
    drawable.
    """
    q = frame.arms["main"].q
    J = frame.robot.chain.jacobian(q, frame.ee_link, frame.ee_point)[:3]
    mask = frame.params.joint_mask
    if mask is not None:
        J = J[:, np.array(mask, dtype=bool)]
    if J.shape[1] == 0:
        U, S = np.eye(3), np.zeros(3)
    else:
        U, S, _ = np.linalg.svd(J)
        S = np.concatenate((S, np.zeros(3 - len(S))))
    if np.linalg.det(U) < 0:
        U = U.copy()
        U[:, 2] *= -1.0
    floor = 2e-3 * reach
    scale = tuple(float(max(s * ELLIPSOID_SCALE, floor)) for s in S)
    return scale, fc.quaternion.from_matrix(U)
