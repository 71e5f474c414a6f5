"""What a gain sweep runs: :class:`Scenario`, the closed loop of one robot minus the two swept gains.

The browser builds a :class:`Scenario` from its live session; the command line builds one with
:func:`from_robot` from a bundled robot and a scenario name, one of :data:`SCENARIOS`: the app's preset
trajectories (:mod:`app.trajectories`, which the live session uses too) or one of the paper's cases
(``app.paper.cases``, in metres). Nothing here imports :mod:`app.session`: a sweep runs without it.
"""

from __future__ import annotations

import dataclasses
from dataclasses import dataclass

import numpy as np

import fi_core as fc
from app import trajectories
from app.defaults import DEFAULT_SPEED_LIMIT
from fi_core.validation import check_array, check_choice, check_scalar

MAX_DURATION = 20.0
"""Longest sweep, s (one period of the trajectory, at most 20 s)."""
STATIC_DURATION = 5.0
"""Duration of a sweep towards a static target, s."""
MAX_DT = 0.1
"""Largest integration step, s (the app's runner accepts (0, 0.1])."""
PAPER_CASES = ("case1", "case2", "case3", "case4")
"""The paper's case studies (``app.paper.cases``)."""

SCENARIOS = (*trajectories.TRAJECTORIES, *PAPER_CASES)
"""Every scenario name :func:`from_robot` accepts."""


@dataclass(frozen=True, eq=False)  # array fields: compare by identity
class Scenario:
    """One robot's closed loop, ready to be swept. Immutable; validated when built.

    Every robot of a sweep starts from the same state (q0, Theta = 0, t = 0) and follows the same reference;
    only the two swept gains differ from ``params``.
    """

    chain: fc.Chain
    """The kinematic chain (lengths in m)."""
    ee_link: int
    """Index of the link carrying the controlled point."""
    ee_point: np.ndarray
    """(3,) controlled point in that link's frame, m."""
    q0: np.ndarray
    """(n,) start configuration, rad (m for prismatic joints)."""
    params: fc.SimulationParams
    """The current gains, method, task, joint locks (``joint_mask``), obstacle and joint speed limit (scalar
    gains: the sweep sets the per-robot ones)."""
    reference: fc.Reference
    """The target trajectory, or a ``fi_core.StaticPose``."""
    duration: float
    """Simulated time, s, in (0, MAX_DURATION]."""
    dt: float
    """Integration step, s, in (0, MAX_DT]."""
    control_points: fc.ControlPoints | None = None
    """Where the obstacle objective is evaluated (None: the controlled point)."""
    label: str = ""
    """Short human description for titles and logs, e.g. "ur5, line through singularity, pose"."""

    def __post_init__(self) -> None:
        if not isinstance(self.chain, fc.Chain):
            raise fc.InvalidParameterError("chain", self.chain, "an fi_core.Chain")
        if not isinstance(self.params, fc.SimulationParams):
            raise fc.InvalidParameterError("params", self.params, "an fi_core.SimulationParams")
        if getattr(self.params, "per_robot_fields", ()):
            raise fc.InvalidParameterError(
                "params", self.params.per_robot_fields, "scalar gains (the sweep sets the per-robot ones)"
            )
        q0 = self.chain.check_q(self.q0, "q0")
        if q0.shape != (self.chain.n_dof,):
            raise fc.ShapeError("q0", q0.shape, f"({self.chain.n_dof},)")
        object.__setattr__(self, "q0", q0)
        object.__setattr__(self, "ee_link", self.chain.link_index(self.ee_link))
        point = check_array("ee_point", self.ee_point, (3,))
        if point.shape != (3,):
            raise fc.ShapeError("ee_point", point.shape, "(3,)")
        object.__setattr__(self, "ee_point", point)
        if not hasattr(self.reference, "sample"):
            raise fc.InvalidParameterError("reference", self.reference, "an object with sample(t)")
        duration = check_scalar("duration", self.duration, low=0.0, high=MAX_DURATION, low_inclusive=False)
        dt = check_scalar("dt", self.dt, low=0.0, high=MAX_DT, low_inclusive=False)
        if dt > duration:
            raise fc.InvalidParameterError("dt", dt, f"a step no longer than the duration {duration:g} s")
        object.__setattr__(self, "duration", duration)
        object.__setattr__(self, "dt", dt)
        if self.control_points is not None and not isinstance(self.control_points, fc.ControlPoints):
            raise fc.InvalidParameterError("control_points", self.control_points, "an fi_core.ControlPoints or None")

    @property
    def n_steps(self) -> int:
        """Steps of one run: ``round(duration / dt)``."""
        return max(1, round(self.duration / self.dt))

    @property
    def speed_limit(self) -> float:
        """The joint speed limit the score compares with, rad/s (the app's default when none is set)."""
        limit = self.params.joint_speed_limit
        return DEFAULT_SPEED_LIMIT if limit is None else float(limit)

    def simulation(self, params: fc.SimulationParams | None = None, batch: int | None = None) -> fc.Simulation:
        """A fresh closed loop (t = 0, Theta = 0) with ``params`` (default ``self.params``).

        Args:
            params: Parameters, e.g. with per-robot gains of shape (batch,).
            batch: Number of robots B (q0 tiled to (B, n)), or None for a single robot (q0 of shape (n,)).
        """
        q0 = self.q0 if batch is None else np.tile(self.q0, (batch, 1))
        return fc.Simulation(
            self.chain,
            self.params if params is None else params,
            self.reference,
            q0,
            ee_link=self.ee_link,
            ee_point=self.ee_point,
            control_points=self.control_points,
        )


def default_duration(reference: fc.Reference) -> float:
    """One period of the reference, at most MAX_DURATION; STATIC_DURATION for a static target, s.

    Reads ``period`` (``fi_core.Line``, ``fi_core.Circle``), or ``inner.period / speed`` (the app's retimed
    trajectories); anything else without a period gets MAX_DURATION.
    """
    if isinstance(reference, fc.StaticPose):
        return STATIC_DURATION
    period = getattr(reference, "period", None)
    inner = getattr(reference, "inner", None)
    if period is None and inner is not None and getattr(inner, "period", None) is not None:
        period = inner.period / float(getattr(reference, "speed", 1.0))
    if period is None:
        return MAX_DURATION
    return min(float(period), MAX_DURATION)


def from_robot(
    robot: str | None = None,
    scenario: str = "line through singularity",
    task: str | None = None,
    duration: float | None = None,
    method: str | None = None,
) -> Scenario:
    """The scenario the app would run for a bundled robot, at its default gains.

    Args:
        robot: A bundled robot (``robots.available()``), default "ur5"; a paper case fixes its robot (naming
            another one is an error).
        scenario: One of :data:`SCENARIOS`.
        task: "position" or "pose" (default: "pose" for a spatial arm, as the app; "position" in its plane for
            a planar arm). A paper case fixes its task: only that one is accepted.
        duration: Simulated time, s (default :func:`default_duration`; a paper case's own duration, at most
            MAX_DURATION).
        method: One of ``fi_core.METHODS`` (default the scenario's, "fi").

    Raises:
        robots.UnknownRobotError: unknown robot.
        fi_core.InvalidParameterError: unknown scenario, task or method, a task the robot cannot do, a bad
            duration.
    """
    check_choice("scenario", scenario, SCENARIOS)
    if task is not None:
        check_choice("task", task, fc.TASKS)
    if method is not None:
        check_choice("method", method, fc.METHODS)
    if duration is not None:
        duration = check_scalar("duration", duration, low=0.0, high=MAX_DURATION, low_inclusive=False)
    if scenario in PAPER_CASES:
        built = _from_case(scenario, robot, task)
    else:
        built = _from_trajectory(robot or "ur5", scenario, task)
    changes = {"duration": built.duration if duration is None else duration}
    if method is not None:
        changes["params"] = built.params.replace(method=method)
    return dataclasses.replace(built, **changes)


def _from_trajectory(robot: str, name: str, task: str | None) -> Scenario:
    # Imported here, not above: robots loads yourdfpy and trimesh (seconds), which the sweep's worker
    # process, handed a built Scenario, never needs.
    import robots

    model = robots.load(robot)
    chain = model.chain
    planar = getattr(model, "planar_axes", None)
    if planar and task == "pose":
        raise fc.InvalidParameterError("task", task, f"'position' ({robot} is a planar arm)")
    task = task or ("position" if planar else "pose")
    axes = tuple(planar) if planar else (0, 1, 2)
    params = fc.SimulationParams(task=task, position_axes=axes, joint_speed_limit=DEFAULT_SPEED_LIMIT)
    q0 = np.asarray(model.q_default, dtype=float)
    ee = chain.link_index(model.ee_link)
    geometry = trajectories.ArmGeometry.from_chain(chain, q0, ee, None, planar)
    start = fc.Simulation(chain, q0=q0, ee_link=ee).current_pose()
    reference = trajectories.build_trajectory(name, geometry, start)
    label = f"{robot}, {name}, {task}"
    return Scenario(chain, ee, np.zeros(3), q0, params, reference, default_duration(reference), 1e-3, None, label)


def _from_case(name: str, robot: str | None, task: str | None) -> Scenario:
    from app.paper import cases  # here, not above: it loads robots (see _from_trajectory)

    case = cases.build(name, units="m")
    if robot is not None and robot != case.robot:
        raise fc.InvalidParameterError("robot", robot, f"{case.robot!r} ({name} is defined on it)")
    if task is not None and task != case.params.task:
        raise fc.InvalidParameterError("task", task, f"{case.params.task!r} ({name} fixes its task)")
    ee = case.chain.link_index(case.ee_link)
    control_points = None
    if case.obstacle is not None:
        control_points = fc.make_control_points(case.chain, case.control_points, ee, case.ee_point)
    # As the app does when it loads a case: the case's gains, task, locks and obstacle, with the demo's
    # joint speed limit.
    params = case.params.replace(
        joint_mask=None if case.joint_mask is None else tuple(case.joint_mask), joint_speed_limit=DEFAULT_SPEED_LIMIT
    )
    return Scenario(
        case.chain,
        ee,
        case.ee_point,
        case.q0,
        params,
        case.reference,
        min(float(case.duration), MAX_DURATION),
        float(case.dt),
        control_points,
        f"{case.robot}, {case.title}, {case.params.task}",
    )
