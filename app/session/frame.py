"""The immutable :class:`Frame`: everything the view draws, at one instant, in SI units.

The runner publishes a new frame after each batch of steps; the view (scene, panel, plots) reads nothing
but frames, so a frame is self-consistent by construction: its robot (chain, joint names, presets, meshes),
its q, its joint locks and its history always belong together, even while the session switches robots.
Everything is in metres and SI gains, whatever unit the session runs in.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

import fi_core as fc
from app import trajectories
from app.session import diagnostics
from app.session.arms import method_label
from app.session.atlas_watch import AtlasFrame
from app.session.diagnostics import Diagnostics
from app.session.ellipsoid_watch import EllipsoidFrame
from app.session.filter_watch import FilterFrame
from app.session.history import HistoryView
from app.session.joint_limits import JointLimitFrame
from app.session.lesson_player import LessonFrame
from app.session.session import Session
from app.session.sweep_runner import SweepFrame
from app.session.units import w_unit

GIZMO_ROOM = 0.3
"""Half the size of the target's gizmo as a fraction of the reach (``app.view.scene`` draws it 2.5 x 0.12 x
reach): the camera keeps all of it in view."""
ARROW_ROOM = 0.45
"""Room kept around the controlled point for the filter view's arrow, fraction of the reach (its length is
0.3 x reach + σ_min, ``app.session.filter_watch``)."""
GHOST_APART = 0.01
"""A ghost counts as parted from the main arm when a joint differs by more than this (rad) or its
end-effector by more than this fraction of the reach."""


@dataclass(frozen=True, eq=False)
class RobotFrame:
    """The robot shown, as the view needs it (one object per robot switch, shared by its frames)."""

    version: int
    """Increases when the robot changes (the scene rebuilds its meshes, the panel its joint locks)."""
    name: str
    label: str
    """Its Robot dropdown label."""
    model: Any
    """The ``robots.RobotModel`` (immutable): ``new_urdf()`` gives the view its own meshes."""
    chain: fc.Chain
    """The chain in metres (the displayed meshes hang on its joint frames)."""
    joint_names: tuple[str, ...]
    presets: tuple[str, ...]
    choices: tuple[str, ...]
    """Labels of the Robot dropdown (the robots known at start-up)."""
    geometry: trajectories.ArmGeometry
    """Base axis, shoulder and reach, m (scene sizes)."""


@dataclass(frozen=True, eq=False)
class ArmFrame:
    """One displayed arm."""

    q: np.ndarray
    """(n,) joint positions, rad."""
    label: str
    """Method label, e.g. "FI composite (eq. 18)"."""
    diagnostics: Diagnostics | None
    """Latest recorded diagnostics, SI (None before the first recorded step)."""
    separation: float
    """How far it is from the main arm: max(largest joint difference in rad, end-effector distance /
    reach); 0 for the main arm. The view fades a ghost in above ``GHOST_APART``."""


@dataclass(frozen=True, eq=False)
class ObstacleFrame:
    """The obstacle as set in the Obstacle folder, SI."""

    enabled: bool
    center: np.ndarray
    """(3,) mu, m."""
    wxyz: np.ndarray
    """(4,) orientation of R_f."""
    radii: np.ndarray
    """(3,) semi-axes, m."""
    alpha: float
    control_point_mode: str
    version: int
    """Increases when the session moved the obstacle by itself (new robot, case)."""
    points: np.ndarray
    """(P, 3) world positions where f is evaluated, m (empty when off)."""


@dataclass(frozen=True, eq=False)
class Frame:
    """Everything the scene, the panel and the plots display."""

    seq: int
    """Increases with every published frame."""
    applied: int
    """Ticket of the last command applied (``Runner.submit`` returns tickets): the panel re-syncs a widget
    once the command it sent has been applied."""
    robot: RobotFrame
    view_version: int
    """Increases when the camera should frame the scene again (new robot, case loaded)."""
    t: float
    """Session time, s (never runs backwards)."""
    arms: dict[str, ArmFrame]
    """The main arm and the enabled ghosts."""
    ee_position: np.ndarray
    """(3,) controlled point of the main arm, m."""
    ee_wxyz: np.ndarray
    ee_link: int
    """Link carrying the controlled point (index in ``robot.chain``)."""
    ee_point: np.ndarray
    """(3,) controlled point in that link's frame, m."""
    target_position: np.ndarray
    """(3,) reference position now, m."""
    target_wxyz: np.ndarray
    target_source: str
    target_sources: tuple[tuple[str, str], ...]
    """(Target dropdown label, source name) pairs."""
    target_version: int
    """Increases when the session moved the dragged target by itself (reset, preset, robot, case)."""
    obstacle: ObstacleFrame
    params: fc.SimulationParams
    """Parameters of the main arm in force, SI."""
    joint_limits: JointLimitFrame
    """The joint-limit mode, the robot's limits and each arm's smallest margin to them now."""
    w_unit: str
    """Unit of the manipulability w and of DLS w0 for the current task ("m³", "m²")."""
    ghosts: tuple[str, ...]
    """The ghosts shown (enabled, and not of the main arm's own method)."""
    ghost_choices: tuple[str, ...]
    """The ghosts enabled in the panel, shown or not."""
    playing: bool
    resting: bool
    """Nothing moves: the runner steps nothing until a command arrives (``app.session.rest``)."""
    error: str | None
    """Why the run paused (a failed step), or None."""
    notice: str | None
    """Latest rejected command or other information, or None."""
    warning: str | None
    """Near-singular warning for the main arm, or None."""
    rtf: float
    """Real-time factor over the last second (simulated / wall time; 0 when paused)."""
    step_rate: float
    step_cost: float
    """Wall time of one step of all arms, s (moving average)."""
    time_scale: float
    trajectory_speed: float
    case: str | None
    """The paper's case study being played, or None."""
    case_text: str | None
    """What the paper claims in that case and what to watch (markdown)."""
    loading: tuple[str, str] | None
    """("robot", label) or ("case", name) being loaded in the background, or None."""
    units: str
    """Length unit the session runs in ("m", or "cm" in Case III); everything here is in metres."""
    history: HistoryView
    """The recorded rows up to this frame (plots, trails)."""
    intro: bool = False
    """True until the user's first command: the first screen's line through the singularity and its caption."""
    filter_open: bool = False
    """Whether the filter view is open (its analysis may still be pending)."""
    filter: FilterFrame | None = None
    """The filter view's analysis of the main arm (None while the view is closed)."""
    sweep: SweepFrame | None = None
    """The gain map: progress, then the last result."""
    plots: tuple[str, ...] = ()
    """Charts shown (names of ``app.lessons.lesson.PLOTS``); empty: all."""
    lesson: LessonFrame | None = None
    """The lesson step shown in the Lesson panel."""
    ellipsoids: EllipsoidFrame | None = None
    """Every displayed arm's per-method ellipsoids (None while they are off)."""
    view_path: np.ndarray | None = None
    """(k, 3) where the target goes over the next period or case, m (sampled at each ``view_version``)."""
    ellipsoid_view: tuple[bool, str, str] = (False, "velocity", "linear")
    """The Ellipsoids folder's settings in force: (on, kind, part)."""
    atlas: AtlasFrame | None = None
    """The latest singularity atlas of this robot (None before one is computed)."""

    @property
    def position_only(self) -> bool:
        return self.params.task == "position"

    def bounds(self) -> np.ndarray:
        """(k, 3) points the camera must see, m: the robot's link origins, the target with its gizmo, where the
        target goes (a trajectory's period, a case), the obstacle, and the filter view's arrow."""
        reach = self.robot.geometry.reach
        tips = np.vstack([np.eye(3), -np.eye(3)])  # (6, 3): the gizmo's arrows lie along the axes
        points = [
            self.robot.chain.forward(self.arms["main"].q).T_world_link[:, :3, 3],
            self.target_position + GIZMO_ROOM * reach * tips,
        ]
        if self.view_path is not None and len(self.view_path) > 1:
            points.append(self.view_path)
            points.append(_reach_ring(self.robot.geometry))
        if self.obstacle.enabled:
            o = self.obstacle
            points.append(o.center + np.array([o.radii, -o.radii]))
        if self.filter_open:  # the arrow may not be analysed yet: keep its room around the controlled point
            points.append(self.ee_position + ARROW_ROOM * reach * tips)
        return np.vstack(points)


def _reach_ring(geometry: Any) -> np.ndarray:
    """(5, 3) the arm's reach around its shoulder, m: four points on the circle perpendicular to the base axis and
    one above. An arm that follows a path may reach it in any configuration (the FI reaches the far end of the
    line through the base axis over the top, pinv by turning the base half a turn): all lie within the reach."""
    axis = geometry.base_axis
    e1 = np.cross(axis, [1.0, 0.0, 0.0] if abs(axis[0]) < 0.9 else [0.0, 1.0, 0.0])
    e1 /= np.linalg.norm(e1)
    e2 = np.cross(axis, e1)
    return geometry.shoulder + geometry.reach * np.array([e1, -e1, e2, -e2, axis])


class FrameBuilder:
    """Builds frames from a session (on the runner's thread), reusing the robot part while it is unchanged."""

    def __init__(self) -> None:
        self._robot: RobotFrame | None = None
        self._sources: tuple[tuple[str, str], ...] | None = None
        self._path: tuple[int, np.ndarray] | None = None
        """(view_version, the target's path in metres) of the last framing."""

    def view_path(self, s: Session) -> np.ndarray:
        """Where the target goes, m: over the case, or one period of a trajectory (sampled once per framing)."""
        if self._path is None or self._path[0] != s.view_version:
            if s.case.setup is not None:
                horizon = float(s.case.setup.duration)
            else:
                horizon = trajectories.PERIOD / max(s.target.speed, 1e-3)
            self._path = (s.view_version, s.units.to_si(s.target.path(s.arms.main.t, horizon)))
        return self._path[1]

    def robot_frame(self, s: Session) -> RobotFrame:
        if self._robot is None or self._robot.version != s.model_version or self._robot.label != s.robot_label:
            model = s.model
            chain = model.chain
            q0 = np.asarray(model.q_default, dtype=float)
            geometry = trajectories.ArmGeometry.from_chain(chain, q0, model.ee_link, None, model.planar_axes)
            self._robot = RobotFrame(
                s.model_version,
                model.name,
                s.robot_label,
                model,
                chain,
                tuple(model.joint_names),
                tuple(dict.fromkeys(("default", *model.presets))),
                tuple(s.robot_choices),
                geometry,
            )
        return self._robot

    def _target_sources(self, s: Session) -> tuple[tuple[str, str], ...]:
        if self._sources is None:
            cases = tuple((f"paper {name}: {title}", name) for name, title in s.case_titles().items())
            self._sources = (("drag", "drag"), *((t, t) for t in trajectories.TRAJECTORIES), *cases)
        return self._sources

    def build(self, s: Session, seq: int, applied: int, rate: tuple[float, float]) -> Frame:
        """A frame of the session now; ``rate`` is (real-time factor, steps per second)."""
        robot = self.robot_frame(s)
        u = s.units
        main = s.arms.main
        state = s.chain.forward(main.q)
        T_ee = state.T_world_link[s.arms.ee_index]
        ref = main.reference.sample(main.t)
        params_si = u.params_to_si(s.params)
        latest = s.recorder.latest
        arms = {
            name: ArmFrame(s.arms.sims[name].q, method_label(s.arms.sims[name].params), latest[name], 0.0)
            for name in s.arms.running
        }
        arms.update(_ghost_separations(s, arms))
        warning = None
        if latest["main"] is not None:
            warning = diagnostics.near_singular_message(latest["main"], params_si)
        return Frame(
            seq=seq,
            applied=applied,
            robot=robot,
            view_version=s.view_version,
            t=s.recorder.time(main.t),
            arms=arms,
            ee_position=u.to_si(T_ee[:3, :3] @ s.arms.ee_point + T_ee[:3, 3]),
            ee_wxyz=fc.quaternion.from_matrix(T_ee[:3, :3]),
            ee_link=s.arms.ee_index,
            ee_point=u.to_si(s.arms.ee_point),
            target_position=u.to_si(ref.position),
            target_wxyz=np.array(ref.quat, dtype=float),
            target_source=s.target.name,
            target_sources=self._target_sources(s),
            target_version=s.target.version,
            obstacle=_obstacle_frame(s, state),
            params=params_si,
            joint_limits=JointLimitFrame.of(s.joint_limits, robot.chain, {n: a.q for n, a in arms.items()}),
            w_unit=w_unit(s.params),
            ghosts=s.arms.ghosts,
            ghost_choices=s.arms.enabled_ghosts,
            playing=s.playing,
            resting=s.resting,
            error=s.error,
            notice=s.notice,
            warning=warning,
            rtf=rate[0],
            step_rate=rate[1],
            step_cost=s.step_cost,
            time_scale=s.time_scale,
            trajectory_speed=s.target.speed,
            case=s.case.name,
            case_text=s.case.text,
            loading=s.loading,
            units=u.name,
            history=s.recorder.view(),
            intro=s.teaching.intro,
            filter_open=s.teaching.filter.open,
            filter=s.teaching.filter.frame,
            sweep=s.teaching.sweeps.frame,
            plots=s.teaching.plots,
            lesson=s.teaching.lessons.frame,
            ellipsoids=s.teaching.ellipsoids.frame,
            ellipsoid_view=s.teaching.ellipsoids.view,
            atlas=s.teaching.atlas.frame,
            view_path=self.view_path(s),
        )


def _ghost_separations(s: Session, arms: dict[str, ArmFrame]) -> dict[str, ArmFrame]:
    main = arms["main"]
    p_main = s.arms.main.current_pose().position
    out = {}
    for name in s.arms.ghosts:
        arm = arms[name]
        joints = float(np.max(np.abs(arm.q - main.q), initial=0.0))
        ee = float(np.linalg.norm(s.arms.sims[name].current_pose().position - p_main)) / s.geometry.reach
        out[name] = ArmFrame(arm.q, arm.label, arm.diagnostics, max(joints, ee))
    return out


def _obstacle_frame(s: Session, state: Any) -> ObstacleFrame:
    o, u = s.obstacle, s.units
    points = np.zeros((0, 3))
    if s.params.obstacle is not None:
        cp = s.arms.main.control_points
        T = state.T_world_link[list(cp.links)]
        points = u.to_si((T[:, :3, :3] @ cp.points[..., None])[..., 0] + T[:, :3, 3])
    return ObstacleFrame(
        o.enabled, u.to_si(o.center), o.wxyz, u.to_si(o.radii), o.alpha, o.control_points, s.obstacle_version, points
    )
