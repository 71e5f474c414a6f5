"""The bundled robots and :func:`load`, the one entry point that turns a name or a URDF path into a model.

Bundled robots: the paper's arms (``zebra_zero``, ``planar_3r``, URDFs inside this package) and real
arms whose URDFs and meshes come from installed packages, found at run time from the installed
distributions (never a hard-coded path, never the network): ``ur5`` and ``panda`` from
example-robot-data, ``puma560`` from rtb-data.
"""

from __future__ import annotations

import importlib.util
import math
import os
from collections.abc import Callable, Mapping
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

import fi_core as fc
from robots import planar_3r, zebra_zero
from robots.exceptions import UnknownRobotError, UrdfNotFoundError
from robots.robot_model import RobotModel
from robots.urdf_loader import build_chain, default_configuration, default_ee_link, example_robot_data_share, parse_urdf

MODELS_DIR = Path(__file__).resolve().parent / "models"
"""The URDFs bundled inside this package, one directory per robot."""

_PI = math.pi


@dataclass(frozen=True)
class EndEffectorSetup:
    """Default configuration and presets of a bundled robot's chain to one ``ee_link``."""

    q_default: tuple[float, ...]
    """(n,) default configuration, rad or m."""
    presets: Mapping[str, tuple[float, ...]] = field(default_factory=dict)
    """Named (n,) configurations."""


@dataclass(frozen=True)
class BundledRobot:
    """How to find and set up one bundled robot."""

    name: str
    """The name :func:`load` accepts."""
    description: str
    """One line for menus and the README."""
    locate: Callable[[], Path]
    """Returns the URDF path; raises UrdfNotFoundError naming the package to install."""
    ee_link: str
    """Default end-effector link."""
    setups: Mapping[str, EndEffectorSetup]
    """Per ``ee_link``: default configuration and presets (other ee_links get generic defaults)."""
    planar_axes: tuple[int, int] | None = None
    """World axes of the plane of a planar arm."""


def _bundled_file(name: str) -> Callable[[], Path]:
    return lambda: MODELS_DIR / name / f"{name}.urdf"


def _example_robot_data(relative: str) -> Callable[[], Path]:
    def locate() -> Path:
        share = example_robot_data_share()
        if share is None:
            raise UrdfNotFoundError(relative, "example-robot-data is not installed (pip install example-robot-data)")
        return share / "robots" / relative

    return locate


def _rtb_data(relative: str) -> Callable[[], Path]:
    def locate() -> Path:
        # find_spec locates the package without importing it.
        spec = importlib.util.find_spec("rtbdata")
        if spec is None or not spec.submodule_search_locations:
            raise UrdfNotFoundError(relative, "rtb-data is not installed (pip install rtb-data)")
        return Path(next(iter(spec.submodule_search_locations))) / relative

    return locate


# UR5 (ur5_robot.urdf; its zero is the arm stretched horizontally, as in UR's DH model). Home: upper arm
# up, forearm forward, tool down. With DH lengths a2 = 0.425, a3 = 0.39225, d5 = 0.09465 m, det J =
# s3 s5 a2 a3 (a2 c2 + a3 c23 + d5 s234) up to sign: wrist singular at q5 = 0, elbow at q3 = 0, shoulder
# where the last factor vanishes (the wrist over the base axis); with q3 = π/2, q4 = -π/2 that is
# tan q2 = a2 / (a3 + d5).
_UR5_HOME = (0.0, -_PI / 2, _PI / 2, -_PI / 2, -_PI / 2, 0.0)
_UR5_PRESETS = {
    "shoulder singular": (0.0, math.atan2(-0.425, -(0.39225 + 0.09465)), _PI / 2, -_PI / 2, -_PI / 2, 0.0),
    "elbow singular": (0.0, -_PI / 3, 0.0, -_PI / 2, -_PI / 2, 0.0),
    "wrist singular": (0.0, -_PI / 2, _PI / 2, -_PI / 2, 0.0, 0.0),
}

# Panda: Franka's "ready" pose. Elbow singular: shoulder, elbow and wrist centre collinear (the arm at full
# stretch), reached at q4 = -(atan(0.0825 / 0.316) + atan(0.0825 / 0.384)) because of the 8.25 cm elbow
# offsets (q4 = 0 is outside the limits). Shoulder singular: q2 = 0 aligns axes 1 and 3, and with the
# elbow turned sideways (q3 = -π/2) the remaining six axes lose rank too. No wrist preset: the Panda's
# wrist is not spherical (axis 7 is offset by 8.8 cm), so it has no simple wrist singularity.
_PANDA_READY = (0.0, -_PI / 4, 0.0, -3 * _PI / 4, 0.0, _PI / 2, _PI / 4)
_PANDA_PRESETS = {
    "shoulder singular": (0.0, 0.0, -_PI / 2, -3 * _PI / 4, 0.0, _PI / 2, _PI / 4),
    "elbow singular": (
        0.0,
        -_PI / 4,
        0.0,
        -(math.atan2(0.0825, 0.316) + math.atan2(0.0825, 0.384)),
        0.0,
        _PI / 2,
        _PI / 4,
    ),
}

# Puma 560 (rtb-data's URDF: at q = 0 the upper arm is horizontal along +x and the forearm hangs down).
# Default: forearm swung 45° forward, tool down. The upper arm is a2 = 0.4318 m with an elbow offset
# a3 = 0.0203 m, the forearm d4 = 0.4331 m (its joint origins). Elbow singular (stretched):
# tan q3 = a2 / a3; shoulder singular (wrist centre in the vertical plane of the j1 axis, q3 = 0):
# tan q2 = -a2 / (a3 + d4); wrist singular: q5 = 0.
_PUMA_DEFAULT = (0.0, 0.0, _PI / 4, 0.0, _PI / 4, 0.0)
_PUMA_PRESETS = {
    "shoulder singular": (0.0, -math.atan2(0.4318, 0.0203 + 0.4331), 0.0, 0.0, _PI / 4, 0.0),
    "elbow singular": (0.0, 0.0, math.atan2(0.4318, 0.0203), 0.0, _PI / 4, 0.0),
    "wrist singular": (0.0, 0.0, _PI / 4, 0.0, 0.0, 0.0),
}

BUNDLED: dict[str, BundledRobot] = {
    robot.name: robot
    for robot in (
        BundledRobot(
            "zebra_zero",
            "Zebra Zero (IMI), the paper's 6-DoF arm with a spherical wrist (Cases I-III)",
            _bundled_file("zebra_zero"),
            "tool",
            {
                "tool": EndEffectorSetup(zebra_zero.Q0_6DOF, zebra_zero.PRESETS_6DOF),
                "wrist_center": EndEffectorSetup(zebra_zero.Q0_3DOF, zebra_zero.PRESETS_3DOF),
            },
        ),
        BundledRobot(
            "planar_3r",
            "3R planar arm, links 2, 1, 1 m (the paper's Case IV)",
            _bundled_file("planar_3r"),
            "tool",
            {"tool": EndEffectorSetup(planar_3r.Q_DEFAULT, planar_3r.PRESETS)},
            planar_axes=(0, 1),
        ),
        BundledRobot(
            "ur5",
            "Universal Robots UR5, 6-DoF (example-robot-data)",
            _example_robot_data("ur_description/urdf/ur5_robot.urdf"),
            "ee_link",  # the URDF's declared tool frame (this ur5_robot.urdf has no tool0)
            {"ee_link": EndEffectorSetup(_UR5_HOME, _UR5_PRESETS)},
        ),
        BundledRobot(
            "panda",
            "Franka Emika Panda, 7-DoF redundant (example-robot-data)",
            _example_robot_data("panda_description/urdf/panda.urdf"),
            "panda_hand_tcp",  # the declared tool centre point between the fingers (flange: panda_link8)
            {"panda_hand_tcp": EndEffectorSetup(_PANDA_READY, _PANDA_PRESETS)},
        ),
        BundledRobot(
            "puma560",
            "Unimation Puma 560, 6-DoF (rtb-data)",
            _rtb_data("xacro/unimation_puma560_description/urdf/puma560_robot.urdf"),
            "link7",  # the tip (the URDF declares no tool link)
            {"link7": EndEffectorSetup(_PUMA_DEFAULT, _PUMA_PRESETS)},
        ),
    )
}
"""Every bundled robot, by name."""


def available() -> list[str]:
    """Names of the bundled robots, in menu order."""
    return list(BUNDLED)


def load(name_or_path: str | os.PathLike, ee_link: str | None = None) -> RobotModel:
    """Load a bundled robot by name, or any URDF file by path.

    Budget: every file is checked against the caps of :mod:`robots.urdf_checks` before anything big
    is built (at most 4 MiB, 20,000 XML elements, 256 joints in the file, 64 joints on the chain,
    128 MiB of visual meshes, and finite numbers within stated bounds), so a load takes at most about
    0.2 s and 35 MB whatever the file (``benchmarks/urdf_load_budget.py``: a 4 MiB file with 256 joints
    0.15 s and +32 MB peak RSS, a 64-joint chain 45 ms); a bundled arm loads in about 10 ms. The meshes themselves
    are read later, by :meth:`RobotModel.new_urdf` (for the Panda about 0.4 s).

    Threads: ``load`` keeps no state between calls (the only caches are read-only look-ups of installed
    packages), so it may run in a worker thread, and several loads may run at once.

    Args:
        name_or_path: A name from :func:`available`, or the path of a URDF file (a ``PathLike`` is
            always taken as a path).
        ee_link: The end-effector link; the chain runs from the URDF's root link to it. Default: the
            bundled robot's tool link, or for a user URDF its declared tool link (``tool0``, ``*_tcp``,
            ``ee_link``...) or else the tip of its longest chain.

    Returns:
        The model, with its fi_core chain built once.

    Raises:
        UnknownRobotError: Neither a bundled name nor a path (lists the bundled names); also for ``""``.
        UrdfNotFoundError: The URDF file is missing.
        UrdfFileError: The path is a directory, a FIFO, a device, or unreadable.
        UrdfTooLargeError: Beyond a budget above.
        UrdfStructureError: Not one tree: a cycle, a link with two parents, a missing or duplicate link
            or joint, no root or several roots, a joint from a link to itself.
        UrdfValueError: A malformed, non-finite or out-of-bounds number (names the element).
        UrdfError: Malformed XML (parser's message and path).
        UnknownLinkError: ``ee_link`` is not a link of the URDF (lists the links).
        UnsupportedJointError: A floating, planar or mimic joint on the chain (lists supported types).
        NoActuatedJointError: The chain to ``ee_link`` has no actuated joint.
    """
    if isinstance(name_or_path, str):
        bundled = BUNDLED.get(name_or_path)
        if bundled is not None:
            return _load_file(
                bundled.locate(), ee_link, name=bundled.name, description=bundled.description, bundled=bundled
            )
        if not _looks_like_path(name_or_path):
            raise UnknownRobotError(name_or_path, available())
    path = Path(os.fspath(name_or_path)).expanduser()
    return _load_file(path, ee_link, name=path.stem, description=f"URDF {path.name}")


def _looks_like_path(text: str) -> bool:
    """Whether a name that is not a bundled robot should be read as a path (and reported as a missing file)."""
    if not text.strip():
        return False
    separators = [os.sep] + ([os.altsep] if os.altsep else [])
    return Path(text).suffix != "" or any(s in text for s in separators) or os.path.lexists(text)


def _load_file(
    path: Path, ee_link: str | None, *, name: str, description: str, bundled: BundledRobot | None = None
) -> RobotModel:
    parsed = parse_urdf(path)
    if ee_link is None:
        ee_link = bundled.ee_link if bundled is not None else default_ee_link(parsed)
    chain = build_chain(parsed, ee_link)
    q_default = default_configuration(chain.lower, chain.upper)
    presets: dict[str, np.ndarray] = {}
    if bundled is not None:
        setup = bundled.setups.get(ee_link)
        if setup is not None:
            q_default = np.array(setup.q_default, dtype=float)
            presets = {key: np.array(value, dtype=float) for key, value in setup.presets.items()}
        else:
            q_default, presets = _carry_over(bundled, build_chain(parsed, bundled.ee_link), chain, q_default)
    return RobotModel(
        name=name,
        description=description,
        urdf_path=parsed.path,
        ee_link=ee_link,
        chain=chain,
        q_default=q_default,
        presets={"default": q_default, **presets},
        planar_axes=bundled.planar_axes if bundled is not None else None,
        _parsed=parsed,
    )


def _carry_over(
    bundled: BundledRobot, default_chain: fc.Chain, chain: fc.Chain, fallback: np.ndarray
) -> tuple[np.ndarray, dict[str, np.ndarray]]:
    """Default configuration and presets for a bundled robot loaded with another ``ee_link``.

    Joint values are taken by name from the default chain's setup when the new chain's joints are among
    its joints. Presets carry over only when the joints are exactly the same: the new end effector is
    then rigidly attached to the same last moving link, so J changes by a rigid-offset transform and
    keeps its rank (singular presets stay singular); on a shorter chain they would mean nothing.
    """
    setup = bundled.setups[bundled.ee_link]
    by_name = dict(zip(default_chain.actuated_joint_names, setup.q_default, strict=True))
    if not set(chain.actuated_joint_names) <= set(by_name):
        return fallback, {}
    q_default = np.array([by_name[name] for name in chain.actuated_joint_names])
    if chain.actuated_joint_names != default_chain.actuated_joint_names:
        return q_default, {}
    return q_default, {key: np.array(value, dtype=float) for key, value in setup.presets.items()}
