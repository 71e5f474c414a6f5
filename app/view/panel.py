"""The control panel (folders Robot / Task / Solver / Obstacle / Simulation / Export) and its refresh.

Every widget is bound (:mod:`app.view.bindings`) to a named handler of :mod:`app.view.handlers` that turns
its value into a command, and to a function of the frame that says which value is in force. :meth:`Panel.refresh`
shows a frame: the status line, the readouts, the labels with their units, the case's text, and every
widget re-synchronised to the session's values (quietly: values the panel sets never become commands).
The panel reads nothing but frames.
"""

from __future__ import annotations

import functools
import math
import threading
from collections.abc import Callable
from typing import Any

import viser

from app.session.dispatch import MAX_OBSTACLE_RADIUS, TIME_SCALE_RANGE
from app.session.frame import Frame
from app.view import handlers as h
from app.view import teach_handlers as th
from app.view.applicability import CONTROLS, inapplicable
from app.view.bindings import Bindings
from app.view.exporter import Exporter
from app.view.joint_limit_controls import JointLimitControls
from app.view.log_control import LogControl
from app.view.plots import Plots
from app.view.scene import Scene
from app.view.solver_folder import GAMMA_EXPONENT_RANGE, W0_EXPONENT_RANGE, refresh_solver, solver_folder
from app.view.status import busy_line, rate_text, status_text
from app.view.teach_panel import TeachPanels

__all__ = ["ALPHA_EXPONENT_RANGE", "GAMMA_EXPONENT_RANGE", "W0_EXPONENT_RANGE", "Panel"]

ALPHA_EXPONENT_RANGE = (-2.0, 4.0)
LAMBDA_RANGE = (0.5, 200.0)
PLOTS_WIDTH = 360
"""Width of the plots panel docked on the left, px."""
STATUS_SIZE = (515, 205)
"""Width and height of the status panel floating at the bottom left of the 3D view, px."""
INTRO = (
    "**fi-demo: Filtered Inverse kinematics.** Drag the **yellow ball** (the target, at the centre of the "
    "arrows and rings: drag an arrow or a plane to move it, a ring to turn it), or pick a trajectory in Task, "
    "and watch the arm through singularities. Ghosts (the other methods): FI teal, DLS orange, pinv red."
)


class Panel:
    """The control panel on ``server.gui``.

    Args:
        server: The viser server.
        submit: Queues a command, returns its ticket (``Runner.submit``).
        scene: The 3D scene (display toggles, "Frame view").
        frame: The first frame (the controls start from it).
    """

    def __init__(self, server: viser.ViserServer, submit: Callable[[Any], int], scene: Scene, frame: Frame) -> None:
        self.server = server
        self.scene = scene
        self.bindings = Bindings(submit)
        self.exporter = Exporter(server, lambda: self.last_frame)
        self._rebuild_lock = threading.Lock()
        self._robot: object | None = None
        self._texts: dict[str, str] = {}
        self.last_frame = frame
        gui = server.gui
        gui.configure_theme(control_width="large", show_logo=False, show_share_button=False, brand_color=(28, 126, 214))
        self.gui_title = gui.add_markdown(INTRO)
        self.gui_frame_view = gui.add_button(
            "Frame view", icon=viser.Icon.FOCUS_CENTERED, hint="robot, target, obstacle"
        )
        self.gui_frame_view.on_click(self.on_frame_view)
        _robot_folder(self, frame)
        _task_folder(self, frame)
        solver_folder(self, frame)
        _obstacle_folder(self, frame)
        _simulation_folder(self, frame)
        # The status line in its own small panel floating at the bottom of the 3D view: always in view,
        # whatever the controls or the plots are scrolled to (a docked split would take half a column).
        self.panel_status = gui.add_panel()
        with self.panel_status.add_tab("Status", viser.Icon.INFO_CIRCLE):
            self.gui_status = gui.add_markdown("starting...")
        self.panel_plots = gui.add_panel()
        self.tab_plots = self.panel_plots.add_tab("Plots: last 10 s", viser.Icon.CHART_LINE)
        self.teach = TeachPanels(server, self.bindings, self.tab_plots, frame)  # above the plots
        with self.tab_plots:  # shown while a lesson step shows only some charts
            self.gui_all_plots = self.bindings.bind_button(
                gui.add_button("Show all charts", icon=viser.Icon.CHART_LINE, visible=False,
                               hint="this lesson step shows only the charts it talks about"),
                th.show_all_plots,
            )  # fmt: skip
        self.plots = Plots(gui, self.tab_plots)
        self.panel_plots.dock_left()
        self.panel_plots.set_width(PLOTS_WIDTH)
        self.joint_limit_controls = JointLimitControls(self, frame)  # its folder, and its chart under the plots
        gui.main_panel.dock_right()  # the 3D view in between, only the status line floating over its bottom
        self.panel_status.float(x=8, y=-8, width=STATUS_SIZE[0], height=STATUS_SIZE[1])
        self.teach.add_folders(frame)  # Lessons, Gain map
        with gui.add_folder("Export", expand_by_default=False):
            gui.add_markdown(
                "One click downloads the last run (up to 2 min at 100 Hz, every arm) as a plain CSV: one header "
                "row, units in the column names, t_s from 0, angles as simulated and wrapped."
            )
            self.gui_export = gui.add_button("Download CSV", icon=viser.Icon.DOWNLOAD)
            self.gui_export.on_click(self.exporter.on_click)
            self.exporter.button = self.gui_export
        self._hints = {name: getattr(self, f"gui_{name}").hint for name in CONTROLS}
        self.refresh(frame)

    # ------------------------------------------------------------------ callbacks that are not commands
    def on_frame_view(self, _: Any) -> None:
        self.scene.frame_view()

    def on_ellipsoid(self, event: Any) -> None:
        self.scene.show_ellipsoid = bool(event.target.value)

    def on_trails(self, event: Any) -> None:
        self.scene.show_trails = bool(event.target.value)

    # ------------------------------------------------------------------ refresh (render thread)
    def rebuild_robot_controls(self, frame: Frame) -> None:
        """Robot dropdown, presets and joint-lock checkboxes for the frame's robot (at start, after a switch)."""
        with self._rebuild_lock:
            robot = frame.robot
            for box in getattr(self, "gui_locks", []):
                self.bindings.unbind(box)
                box.remove()
            self.gui_locks = []
            with self.folder_locks:
                for i, name in enumerate(robot.joint_names):
                    box = self.server.gui.add_checkbox(f"lock {name}", False)
                    self.bindings.bind(box, functools.partial(h.joint_lock, i), functools.partial(_locked, i))
                    self.gui_locks.append(box)
            self.gui_robot.options = robot.choices
            self.gui_preset.options = robot.presets
            self.gui_preset.value = next((p for p in robot.presets if "singular" in p), robot.presets[0])
            self._robot = robot

    def show_busy(self, what: str) -> None:
        """Put a busy line on the status line now (before slow work on the render thread, e.g. new meshes);
        the next :meth:`refresh` replaces it."""
        text = busy_line(what) + "  \n" + self._texts.get("gui_status", "")
        self.gui_status.content = text
        self._texts["gui_status"] = text

    def refresh(self, frame: Frame) -> None:
        """Show a frame in the panel (a few times per second)."""
        self.last_frame = frame
        if frame.robot is not self._robot:
            self.rebuild_robot_controls(frame)
        self.bindings.sync(frame)
        texts = {
            "gui_status": status_text(frame),
            "gui_rate": rate_text(frame),
            "gui_case_text": frame.case_text or "",
        }
        labels = {"gui_play": "Pause" if frame.playing else "Play"}
        for name, text in texts.items():
            if self._texts.get(name) != text:
                getattr(self, name).content = text
                self._texts[name] = text
        for name, label in labels.items():
            if self._texts.get(name) != label:
                getattr(self, name).label = label
                self._texts[name] = label
        self.gui_case_text.visible = frame.case_text is not None
        refresh_solver(self, frame)
        self._grey_out(frame)
        self.gui_play.icon = viser.Icon.PLAYER_PAUSE if frame.playing else viser.Icon.PLAYER_PLAY
        self.gui_all_plots.visible = bool(frame.plots)
        self.plots.update(frame)
        self.joint_limit_controls.refresh(frame)
        self.teach.refresh(frame)

    def _grey_out(self, frame: Frame) -> None:
        """Controls the method, the ghosts and the task ignore are disabled, the reason in their tooltip."""
        why = inapplicable(frame)
        for name in CONTROLS:
            control = getattr(self, name, None)
            if isinstance(control, LogControl):
                control.set_disabled(name in why, why.get(name))
                continue
            handle = getattr(self, f"gui_{name}")
            hint = why.get(name, self._hints[name])
            if handle.disabled != (name in why):
                handle.disabled = name in why
            if handle.hint != hint:
                handle.hint = hint


def _locked(index: int, frame: Frame) -> bool | None:
    mask = frame.params.joint_mask
    if index >= len(frame.robot.joint_names):
        return None
    return False if mask is None else not mask[index]


def _robot_folder(p: Panel, frame: Frame) -> None:
    gui, bind = p.server.gui, p.bindings
    p.folder_robot = gui.add_folder("Robot", expand_by_default=False)
    with p.folder_robot:
        robot = frame.robot
        p.gui_robot = gui.add_dropdown("Robot", robot.choices, initial_value=robot.label, hint="switch arm")
        bind.bind(p.gui_robot, h.robot, _robot_shown)
        p.gui_preset = gui.add_dropdown("Preset", robot.presets, initial_value=robot.presets[0])
        p.gui_go_preset = gui.add_button("Go to preset", hint="teleport every arm there, Theta = 0")
        bind.bind_button(p.gui_go_preset, lambda: h.preset(p.gui_preset.value))
        p.gui_reset_pose = bind.bind_button(gui.add_button("Reset pose"), h.reset_pose)
        p.folder_locks = gui.add_folder("Joint locks", expand_by_default=False)


def _robot_shown(frame: Frame) -> str:
    if frame.loading is not None and frame.loading[0] == "robot":
        return frame.loading[1]
    return frame.robot.label


def _source_shown(frame: Frame) -> str | None:
    name = frame.loading[1] if frame.loading is not None and frame.loading[0] == "case" else frame.target_source
    return next((label for label, n in frame.target_sources if n == name), None)


def _speed_limit_shown(frame: Frame) -> float | None:
    """The joint speed limit as its box shows it: 2 decimals (2π read "6.28318" in a box cut at 5 digits)."""
    limit = frame.params.joint_speed_limit
    return None if limit is None else round(float(limit), 2)


def _task_folder(p: Panel, frame: Frame) -> None:
    gui, bind = p.server.gui, p.bindings
    prm = frame.params
    with gui.add_folder("Task"):
        labels = {label: name for label, name in frame.target_sources}
        p.gui_source = gui.add_dropdown("Target", tuple(labels), initial_value=_source_shown(frame))
        bind.bind(p.gui_source, lambda label: h.target_source(labels.get(label, label)), _source_shown)
        p.gui_case_text = gui.add_markdown("", visible=False)
        p.gui_speed = gui.add_slider("Speed [x]", 0.1, 4.0, 0.05, 1.0, hint="trajectory speed multiplier")
        bind.bind(p.gui_speed, h.trajectory_speed, lambda f: f.trajectory_speed)
        p.gui_reset_target = bind.bind_button(gui.add_button("Reset target to end-effector"), h.reset_target)
        task = h.label_of(h.TASK_CHOICES, prm.task)
        p.gui_task = bind.bind(
            gui.add_dropdown("Task", tuple(h.TASK_CHOICES), initial_value=task),
            h.task,
            lambda f: h.label_of(h.TASK_CHOICES, f.params.task),
        )
        # Marks away from the low end: the default (5) sits next to it and the handle covered the "0.5" label.
        marks = ((50.0, "50"), (100.0, "100"), (LAMBDA_RANGE[1], f"{LAMBDA_RANGE[1]:g}"))
        p.gui_lambda_p = bind.bind(
            gui.add_slider("Λp [1/s]", *LAMBDA_RANGE, 0.5, float(prm.lambda_p), marks=marks,
                           hint=f"position gain Λp, {LAMBDA_RANGE[0]:g} .. {LAMBDA_RANGE[1]:g} 1/s"),
            h.lambda_p, lambda f: f.params.lambda_p,
        )  # fmt: skip
        p.gui_lambda_o = bind.bind(
            gui.add_slider("Λo [1/s]", *LAMBDA_RANGE, 0.5, float(prm.lambda_o), marks=marks,
                           hint=f"orientation gain Λo, {LAMBDA_RANGE[0]:g} .. {LAMBDA_RANGE[1]:g} 1/s"),
            h.lambda_o, lambda f: f.params.lambda_o,
        )  # fmt: skip


def _obstacle_folder(p: Panel, frame: Frame) -> None:
    gui, bind = p.server.gui, p.bindings
    o = frame.obstacle
    with gui.add_folder("Obstacle", expand_by_default=False):
        p.gui_obstacle = bind.bind(gui.add_checkbox("Avoid obstacle", o.enabled), h.obstacle_enabled,
                                   lambda f: f.obstacle.enabled)  # fmt: skip
        p.alpha = LogControl(
            gui, bind, "αf", ALPHA_EXPONENT_RANGE, float(o.alpha), h.obstacle_alpha, lambda f: float(f.obstacle.alpha),
            "obstacle gain α_f of eq. (36): the slider is logarithmic, the box takes the value itself",
        )  # fmt: skip
        p.gui_alpha, p.gui_alpha_box = p.alpha.gui_slider, p.alpha.gui_box
        p.gui_radii = gui.add_vector3(
            "Radii [m]", tuple(float(r) for r in o.radii), min=(0.005,) * 3, max=(MAX_OBSTACLE_RADIUS,) * 3, step=0.005
        )
        bind.bind(p.gui_radii, h.obstacle_radii, lambda f: tuple(float(r) for r in f.obstacle.radii))
        mode = h.label_of(h.CONTROL_POINT_CHOICES, o.control_point_mode)
        p.gui_points = bind.bind(
            gui.add_dropdown("f evaluated at", tuple(h.CONTROL_POINT_CHOICES), initial_value=mode),
            h.control_points,
            lambda f: h.label_of(h.CONTROL_POINT_CHOICES, f.obstacle.control_point_mode),
        )


def _simulation_folder(p: Panel, frame: Frame) -> None:
    gui, bind = p.server.gui, p.bindings
    with gui.add_folder("Simulation"):
        p.gui_play = gui.add_button("Pause", icon=viser.Icon.PLAYER_PAUSE)
        bind.bind_button(p.gui_play, lambda: h.play_pause(p.last_frame.playing))
        p.gui_step = bind.bind_button(gui.add_button("Step 1 ms", icon=viser.Icon.PLAYER_TRACK_NEXT), h.step)
        p.gui_reset = bind.bind_button(
            gui.add_button("Reset", icon=viser.Icon.REFRESH,
                           hint="t = 0 at the default pose (or the case's start); your settings stay"),
            h.reset,
        )  # fmt: skip
        p.gui_restore = bind.bind_button(
            gui.add_button("Restore defaults", icon=viser.Icon.ARROW_BACK_UP,
                           hint="every setting back to this robot's defaults (the case's, during a case), then Reset"),
            h.restore_defaults,
        )  # fmt: skip
        p.gui_time_scale = bind.bind(
            gui.add_slider("Time scale", *TIME_SCALE_RANGE, 0.05, frame.time_scale), h.time_scale,
            lambda f: f.time_scale,
        )  # fmt: skip
        p.gui_speed_limit = gui.add_slider(
            "Joint speed limit [rad/s]", 0.5, 50.0, 0.5, _speed_limit_shown(frame) or round(2 * math.pi, 2),
            hint="every displayed arm is slowed down uniformly above this (pinv would fly off otherwise); "
            "the plots show the commanded speed before the limit",
        )  # fmt: skip
        bind.bind(p.gui_speed_limit, h.speed_limit, _speed_limit_shown)
        p.gui_ellipsoid = gui.add_checkbox("Manipulability ellipsoid", p.scene.show_ellipsoid)
        p.gui_ellipsoid.on_update(p.on_ellipsoid)
        p.gui_trails = gui.add_checkbox("Trails", p.scene.show_trails)
        p.gui_trails.on_update(p.on_trails)
        p.gui_rate = gui.add_markdown("")
