"""URDF files to ``fi_core`` chains: parse once, pick the serial chain to ``ee_link``, resolve meshes.

The URDF is parsed once with yourdfpy (no meshes, no scene graph); the joints from the root link to
``ee_link`` become one :class:`fi_core.Chain`, and branches (grippers, mimic fingers, sensor frames)
are left out of it. The parsed model is kept, with every visual mesh resolved to an absolute path (or
replaced by a placeholder sphere when the file is missing), so that display copies can be made later
without touching the file system again for names.

Joint semantics: ``revolute`` and ``continuous`` become fi_core ``"revolute"`` (continuous joints, and
limits the URDF leaves out, are unlimited: ``-inf``/``inf``), ``prismatic`` stays prismatic (metres)
and ``fixed`` is folded by the chain. ``floating`` and ``planar`` joints, and mimic joints, cannot be
part of a serial chain and raise :class:`~robots.exceptions.UnsupportedJointError` when they lie
between the root and ``ee_link`` (never silently treated as fixed). Axes are normalised, as the URDF
specification, KDL and Pinocchio do.
"""

from __future__ import annotations

import copy
import importlib.metadata
import io
import os
import re
import warnings
from dataclasses import dataclass
from functools import cache
from pathlib import Path

import numpy as np
import trimesh
import yourdfpy

import fi_core as fc
from robots import urdf_checks
from robots.exceptions import (
    MeshNotFoundWarning,
    NoActuatedJointError,
    UnknownLinkError,
    UnsupportedJointError,
    UrdfError,
    UrdfTooLargeError,
)

SUPPORTED_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed")
"""URDF joint types a chain can hold (``floating`` and ``planar`` cannot)."""

TOOL_LINK_PATTERN = re.compile(r"(?:^|_)(?:tool0|tool|tcp|ee_link|ee|eef|end_effector|flange)$", re.IGNORECASE)
"""Link names that declare a tool frame (``tool0``, ``panda_hand_tcp``, ``ee_link``...)."""

PLACEHOLDER_RADIUS = 0.02
"""Radius of the sphere shown in place of a missing mesh, m."""

_ACTUATED = ("revolute", "continuous", "prismatic")


@dataclass(frozen=True)
class ParsedUrdf:
    """A URDF parsed once: the model with resolved meshes and its tree structure."""

    path: Path
    """The URDF file (absolute)."""
    robot: yourdfpy.Robot
    """The parsed model; visual mesh filenames are absolute paths (missing ones became spheres)."""
    root_link: str
    """The link that is no joint's child."""
    link_names: tuple[str, ...]
    """Every link, in file order."""
    joint_to_child: dict[str, yourdfpy.Joint]
    """The joint whose child is each non-root link."""

    def path_to(self, link: str) -> list[yourdfpy.Joint]:
        """Joints from the root to ``link``, root side first."""
        if link not in self.link_names:
            raise UnknownLinkError(link, self.link_names, self.path)
        joints = []
        while link != self.root_link:
            joint = self.joint_to_child[link]
            joints.append(joint)
            link = joint.parent
        return joints[::-1]

    def new_urdf(self) -> yourdfpy.URDF:
        """A fresh yourdfpy URDF with a scene graph and its meshes loaded (for display)."""
        return yourdfpy.URDF(
            robot=copy.deepcopy(self.robot),
            build_scene_graph=True,
            load_meshes=True,
            filename_handler=yourdfpy.filename_handler_null,
        )


def parse_urdf(path: str | os.PathLike) -> ParsedUrdf:
    """Parse a URDF file (no meshes loaded), check it within the loader's budget, resolve its mesh files.

    The checks of :mod:`robots.urdf_checks` run first, on the bytes read once: the file is a regular file
    of at most ``MAX_URDF_BYTES``, well-formed XML within the element budget, one tree of at most
    ``MAX_JOINTS`` joints with unique names, and every number finite and within bounds. Only then does
    yourdfpy parse it (from the same bytes: no second read of a file that may have changed).

    Raises:
        UrdfNotFoundError: The file does not exist.
        UrdfFileError: A directory, a FIFO, a device, or unreadable.
        UrdfTooLargeError: Beyond a budget (file size, XML elements or depth, joints, mesh bytes).
        UrdfStructureError: Not one tree (cycle, two parents, missing or duplicate names...).
        UrdfValueError: A malformed, non-finite or absurd number (named with its element).
        UrdfError: Malformed XML (with the parser's message), not a ``<robot>``, no link.
    """
    path = Path(path).expanduser().resolve()
    data = urdf_checks.read_urdf_bytes(path)
    root = urdf_checks.parse_xml(data, path)
    root_link, link_names = urdf_checks.check_tree(root, path)
    urdf_checks.check_numbers(root, path)
    try:
        robot = yourdfpy.URDF.load(io.BytesIO(data), build_scene_graph=False, load_meshes=False).robot
    except Exception as err:  # yourdfpy raises KeyError/AttributeError/ValueError on bad content
        raise UrdfError(path, f"yourdfpy could not parse it: {type(err).__name__}: {err}") from None
    if tuple(link.name for link in robot.links) != link_names:  # yourdfpy's recovering parser dropped some
        raise UrdfError(path, "yourdfpy read other links than the file defines")
    joint_to_child = {joint.child: joint for joint in robot.joints}
    for joint in robot.joints:
        # Display copies use yourdfpy's FK, which translates prismatic joints by q * axis unnormalised;
        # normalise here so the display moves exactly like the chain.
        if joint.axis is not None and np.linalg.norm(joint.axis) > 0:
            joint.axis = np.asarray(joint.axis, dtype=float) / np.linalg.norm(joint.axis)
    _resolve_visual_meshes(robot, path)
    return ParsedUrdf(path, robot, root_link, link_names, joint_to_child)


def default_ee_link(parsed: ParsedUrdf) -> str:
    """The declared tool link if there is one, else the tip of the longest chain.

    Chains through mimic or unsupported joints are skipped (they end in gripper fingers or cannot be
    represented). Among declared tool links (see ``TOOL_LINK_PATTERN``) and among leaf links, the one
    with the most actuated joints wins, then the one with the most joints, then the first in the file.
    """
    parents = {j.parent for j in parsed.robot.joints}

    def score(link: str) -> tuple[int, int] | None:
        joints = parsed.path_to(link)
        if any(j.mimic is not None or j.type not in SUPPORTED_JOINT_TYPES for j in joints):
            return None
        return sum(j.type in _ACTUATED for j in joints), len(joints)

    for candidates in (
        [name for name in parsed.link_names if TOOL_LINK_PATTERN.search(name)],
        [name for name in parsed.link_names if name not in parents],
    ):
        scored = [(s, -i, name) for i, name in enumerate(candidates) if (s := score(name)) and s[0] > 0]
        if scored:
            return max(scored)[2]
    # Nothing usable: the deepest leaf, so that building its chain raises the precise error.
    leaves = [name for name in parsed.link_names if name not in parents]
    return max(leaves, key=lambda name: len(parsed.path_to(name)))


def build_chain(parsed: ParsedUrdf, ee_link: str) -> fc.Chain:
    """The fi_core chain from the root link to ``ee_link`` (root link at the world origin).

    Raises:
        UnknownLinkError: ``ee_link`` is not a link of the URDF.
        UnsupportedJointError: A floating, planar or mimic joint lies on the chain.
        NoActuatedJointError: The chain has no revolute, continuous or prismatic joint.
        UrdfTooLargeError: More than ``MAX_CHAIN_JOINTS`` joints on the chain.
        UrdfError: A joint the chain rejects (zero axis, lower > upper, non-rigid origin).
    """
    urdf_joints = parsed.path_to(ee_link)
    if len(urdf_joints) > urdf_checks.MAX_CHAIN_JOINTS:
        raise UrdfTooLargeError(
            parsed.path,
            "chain joints",
            len(urdf_joints),
            urdf_checks.MAX_CHAIN_JOINTS,
            f"the chain from the root to ee_link {ee_link!r} has {len(urdf_joints)} joints, more than the "
            f"{urdf_checks.MAX_CHAIN_JOINTS} the loader accepts (choose an ee_link nearer the root)",
        )
    joints = []
    for j in urdf_joints:
        if j.type not in SUPPORTED_JOINT_TYPES:
            raise UnsupportedJointError(parsed.path, j.name, str(j.type), SUPPORTED_JOINT_TYPES)
        if j.mimic is not None and j.type != "fixed":
            # A mimic joint is driven by another joint: not an independent DoF of a serial chain.
            raise UnsupportedJointError(
                parsed.path, j.name, f"mimic ({j.type} mimicking {j.mimic.joint!r})", SUPPORTED_JOINT_TYPES
            )
        lower, upper = _limits(j)
        T = np.eye(4) if j.origin is None else np.asarray(j.origin, dtype=float)
        axis = np.array([1.0, 0.0, 0.0]) if j.axis is None else np.asarray(j.axis, dtype=float)
        joint_type = {"continuous": "revolute"}.get(j.type, j.type)
        try:
            joints.append(fc.Joint(j.name, joint_type, j.parent, j.child, T, axis, lower, upper))
        except fc.FiError as err:
            raise UrdfError(parsed.path, f"joint {j.name!r}: {err}") from None
    if not any(j.joint_type != "fixed" for j in joints):
        raise NoActuatedJointError(parsed.path, ee_link, [j.name for j in joints])
    return fc.Chain(joints)


def default_configuration(lower: np.ndarray, upper: np.ndarray) -> np.ndarray:
    """(n,) zero where the limits allow it, else the middle of the range (or its finite end)."""
    lower, upper = np.asarray(lower, dtype=float), np.asarray(upper, dtype=float)
    q = np.zeros_like(lower)
    for i, (lo, hi) in enumerate(zip(lower, upper, strict=True)):
        if lo > 0 or hi < 0:
            q[i] = 0.5 * (lo + hi) if np.isfinite(lo) and np.isfinite(hi) else (lo if np.isfinite(lo) else hi)
    return q


def resolve_mesh_filename(filename: str, urdf_path: Path) -> Path:
    """Absolute path of a mesh named in a URDF (the path it would be at, when it is missing).

    ``package://pkg/rest`` is looked for in every ancestor directory of the URDF that is named ``pkg``
    or contains ``pkg`` (the ROS layout, also used by example-robot-data and rtb-data), then in
    ``$ROS_PACKAGE_PATH`` and in the share directory of the installed example-robot-data.
    ``file://`` and absolute paths are taken as they are; relative paths are relative to the URDF.
    """
    urdf_dir = urdf_path.parent
    if filename.startswith("package://"):
        package, _, rest = filename[len("package://") :].partition("/")
        candidates = []
        for parent in (urdf_dir, *urdf_dir.parents):
            if parent.name == package:
                candidates.append(parent / rest)
            candidates.append(parent / package / rest)
        candidates += [root / package / rest for root in _package_roots()]
        for candidate in candidates:
            if candidate.is_file():
                return candidate
        return candidates[0]
    if filename.startswith("file://"):
        filename = filename[len("file://") :]
    path = Path(filename).expanduser()
    return path if path.is_absolute() else urdf_dir / path


@cache
def example_robot_data_share() -> Path | None:
    """``<prefix>/share/example-robot-data`` of the installed example-robot-data distribution, or None.

    Found from the distribution's own file list (the cmeel prefix lives in site-packages, wherever that
    is), never from a hard-coded path.
    """
    try:
        dist = importlib.metadata.distribution("example-robot-data")
    except importlib.metadata.PackageNotFoundError:
        return None
    marker = "share/example-robot-data/package.xml"
    for file in dist.files or ():
        if str(file).replace(os.sep, "/").endswith(marker):
            return Path(str(dist.locate_file(file))).resolve().parent
    return None


def _package_roots() -> list[Path]:
    roots = [Path(p) for p in os.environ.get("ROS_PACKAGE_PATH", "").split(os.pathsep) if p]
    share = example_robot_data_share()
    if share is not None:
        roots.append(share.parent)
    return roots


def _resolve_visual_meshes(robot: yourdfpy.Robot, urdf_path: Path) -> None:
    """Make visual mesh filenames absolute; a missing file warns and becomes a small sphere.

    Raises:
        UrdfTooLargeError: The mesh files add up to more than ``MAX_MESH_BYTES`` (checked from their
            sizes, before any is read).
    """
    total = 0
    for link in robot.links:
        for visual in link.visuals:
            mesh = visual.geometry.mesh if visual.geometry is not None else None
            if mesh is None:
                continue
            resolved = resolve_mesh_filename(mesh.filename, urdf_path)
            if not resolved.is_file():  # also False for a FIFO or a device: never opened
                problem = f"not found (looked for {resolved})"
            elif resolved.suffix.lower().lstrip(".") not in _mesh_formats():
                problem = f"in a format trimesh cannot read ({resolved.suffix})"
            else:
                mesh.filename = str(resolved)
                total += resolved.stat().st_size
                if total > urdf_checks.MAX_MESH_BYTES:
                    raise UrdfTooLargeError(
                        urdf_path,
                        "mesh bytes",
                        total,
                        urdf_checks.MAX_MESH_BYTES,
                        f"its visual meshes add up to more than {urdf_checks.MAX_MESH_BYTES / 2**20:g} MiB "
                        f"(at link {link.name!r}); use simplified meshes",
                    )
                continue
            warnings.warn(
                f"mesh {mesh.filename!r} of link {link.name!r} in {urdf_path} {problem}; "
                f"showing a sphere of radius {PLACEHOLDER_RADIUS} m instead",
                MeshNotFoundWarning,
                stacklevel=5,  # the caller of robots.load
            )
            visual.geometry = yourdfpy.Geometry(sphere=yourdfpy.Sphere(radius=PLACEHOLDER_RADIUS))


@cache
def _mesh_formats() -> frozenset[str]:
    return frozenset(trimesh.available_formats())


def _limits(joint: yourdfpy.Joint) -> tuple[float, float]:
    if joint.type in ("continuous", "fixed") or joint.limit is None:
        return -np.inf, np.inf
    lower = -np.inf if joint.limit.lower is None else float(joint.limit.lower)
    upper = np.inf if joint.limit.upper is None else float(joint.limit.upper)
    return lower, upper
