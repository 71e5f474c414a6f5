"""Commands: what a GUI control or a gizmo asks the simulation thread to do.

Each command is a small frozen dataclass. The view's handlers (``app.view.handlers``) build them and queue
them on the :class:`app.session.runner.Runner`, which applies them to the
:class:`app.session.session.Session` between two simulation steps, in order. Commands are *values*: they
carry plain Python numbers, strings and tuples, never references to live state, so a queued command means
the same thing whenever it is applied. Lengths are in metres and gains in SI whatever units the session
runs in (Case III runs in centimetres; the session converts).

Commands marked ``COALESCE`` replace each other: of a flood of gizmo drags only the latest is applied.
Every command is idempotent (applying it twice is applying it once). The panel never turns a value it set
itself into a command (see ``app.view.panel``).
"""

from __future__ import annotations

from dataclasses import dataclass

# --------------------------------------------------------------------------- target and obstacle (scene)


@dataclass(frozen=True)
class SetTarget:
    """Move the dragged target (switches the target source to "drag")."""

    position: tuple[float, float, float]
    """World position, m."""
    wxyz: tuple[float, float, float, float]
    """World orientation, unit quaternion (normalised by the runner)."""


@dataclass(frozen=True)
class ResetTargetToEndEffector:
    """Put the dragged target on the end-effector's current pose (and switch to "drag")."""


@dataclass(frozen=True)
class SetTargetSource:
    """Choose where the reference comes from: "drag" or a trajectory name (see ``app.trajectories``)."""

    name: str


@dataclass(frozen=True)
class SetTrajectorySpeed:
    """Speed multiplier of preset trajectories (1 = nominal); the phase is kept continuous."""

    speed: float


@dataclass(frozen=True)
class SetObstaclePose:
    """Move the obstacle: its gizmo's position is mu, its orientation R_f (eqs. 36-37)."""

    position: tuple[float, float, float]
    """Centre mu, m (world)."""
    wxyz: tuple[float, float, float, float]
    """Orientation of the ellipsoid's axes R_f, unit quaternion."""


@dataclass(frozen=True)
class UpdateObstacle:
    """Change obstacle settings; ``None`` fields stay as they are."""

    enabled: bool | None = None
    alpha: float | None = None
    """Gain alpha_f (eq. 36)."""
    radii: tuple[float, float, float] | None = None
    """Semi-axes, m (square roots of the diagonal of D_f)."""
    control_points: str | None = None
    """Where f is evaluated: "ee", "joints" or "links" (``fi_core.CONTROL_POINT_MODES``)."""


# --------------------------------------------------------------------------- solver and task


@dataclass(frozen=True)
class UpdateParams:
    """Change fields of the shared ``fi_core.SimulationParams`` (validated when applied).

    ``changes`` is a tuple of ``(field, value)`` pairs, e.g. ``(("gamma", 1e5),)``; a tuple rather than a
    dict keeps the command hashable and immutable.
    """

    changes: tuple[tuple[str, object], ...]

    @classmethod
    def of(cls, **changes: object) -> UpdateParams:
        """``UpdateParams.of(gamma=1e5)``."""
        return cls(tuple(changes.items()))


@dataclass(frozen=True)
class SetJointLock:
    """Lock (freeze) or unlock one actuated joint."""

    index: int
    locked: bool


@dataclass(frozen=True)
class ResetTheta:
    """Theta <- 0 (the paper's initial condition) for every FI simulation."""


@dataclass(frozen=True)
class SetGhost:
    """Show (and simulate) or hide a comparison robot driven by a baseline method."""

    method: str
    """"dls" or "pinv"."""
    enabled: bool


@dataclass(frozen=True)
class SetSpeedLimit:
    """Joint speed limit applied to every displayed arm (u scaled down uniformly), rad/s or m/s."""

    limit: float


@dataclass(frozen=True)
class SetJointLimits:
    """Change the joint-limit mode of every arm (``app.session.joint_limits``); ``None`` fields stay."""

    enabled: bool | None = None
    """Respect the joint limits (the objective row of K_+)."""
    clamp: bool | None = None
    """Also clamp joint velocities at the limits (only while ``enabled``)."""
    gain: float | None = None
    """Objective gain alpha_l (``app.session.joint_limits.GAIN_RANGE``)."""


# --------------------------------------------------------------------------- robot and run


@dataclass(frozen=True)
class ApplyPreset:
    """Teleport every arm to a named configuration (``"home"`` or one of ``model.presets``)."""

    name: str


@dataclass(frozen=True)
class SwitchRobot:
    """Load another robot and restart on it, in the background (the current one keeps running meanwhile).

    ``label`` is one of the Robot dropdown's labels, i.e. a robot known at start-up (a bundled name or a
    URDF given on the command line): never a path from a browser.
    """

    label: str


@dataclass(frozen=True)
class LoadCase:
    """Load one of the paper's case studies (``app.paper.cases.CASES``): robot, q0, gains, reference, obstacle."""

    name: str


@dataclass(frozen=True)
class SetPlaying:
    """Play (True) or pause (False)."""

    playing: bool


@dataclass(frozen=True)
class StepOnce:
    """Advance exactly ``count`` steps now (meant for a paused simulation)."""

    count: int = 1


@dataclass(frozen=True)
class Reset:
    """Back to t = 0 at the home pose, Theta = 0, history cleared, error cleared (recovers from a fault)."""


@dataclass(frozen=True)
class RestoreDefaults:
    """Every setting (Task, Solver, Obstacle, Simulation, ghosts) back to the robot's defaults, or to the case's
    own while a case plays, then a Reset."""


@dataclass(frozen=True)
class SetIdle:
    """Nobody is watching (True: no browser connected): stepping pauses without owing the time; False resumes."""

    idle: bool


@dataclass(frozen=True)
class SetTimeScale:
    """Simulated seconds per wall-clock second (0.05 to 2)."""

    scale: float


@dataclass(frozen=True)
class RefuseTyped:
    """A value box holds text that no more typing can make a valid value ("abc", "nan", "-1"): the session
    says so on the status line, naming the box and what it takes (nothing else changes)."""

    control: str
    """The box's name, e.g. "Γ"."""
    text: str
    """What it holds (shortened to 40 characters)."""
    expected: str
    """What it takes, e.g. "a positive number such as 1e4, 100000 or 0.5"."""


Command = (
    SetTarget
    | ResetTargetToEndEffector
    | SetTargetSource
    | SetTrajectorySpeed
    | SetObstaclePose
    | UpdateObstacle
    | UpdateParams
    | SetJointLock
    | ResetTheta
    | SetGhost
    | SetSpeedLimit
    | SetJointLimits
    | ApplyPreset
    | SwitchRobot
    | LoadCase
    | SetPlaying
    | StepOnce
    | Reset
    | RestoreDefaults
    | SetIdle
    | SetTimeScale
    | RefuseTyped
)

COALESCE = (SetTarget, SetObstaclePose)
"""Command types of which only the latest queued instance matters (gizmo drags)."""
