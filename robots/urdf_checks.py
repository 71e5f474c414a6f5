"""What a URDF must pass before anything big is built: a bounded read, a bounded parse, one tree, sane numbers.

Every check here is linear in the size of the file and runs before yourdfpy sees it, so before any
scene graph, mesh or chain exists; a file that fails gets one :class:`~robots.exceptions.UrdfError`
naming the element. With the caps below, loading any file is bounded by construction (at most about
0.2 s and 35 MB for the largest accepted files; see ``robots.load``).

The bounds are far beyond any real arm (the bundled URDFs are 2-15 kB with at most 12 joints and 242
XML elements) and far below what breaks the app: 2,000 joints took 2.7 GB and ran 250 times slower
than real time; 23,000 joints asked numpy for 189 GiB.
"""

from __future__ import annotations

import math
import os
import stat
import xml.etree.ElementTree as ET
from collections.abc import Sequence
from pathlib import Path
from xml.parsers import expat

from robots.exceptions import (
    UrdfError,
    UrdfFileError,
    UrdfNotFoundError,
    UrdfStructureError,
    UrdfTooLargeError,
    UrdfValueError,
)

MAX_URDF_BYTES = 4 * 1024 * 1024
"""Largest URDF file read, bytes (4 MiB; a humanoid with hands is a few hundred kB)."""
MAX_XML_ELEMENTS = 20_000
"""Most XML elements in a URDF (the Panda's has 242)."""
MAX_XML_DEPTH = 32
"""Deepest element nesting (a URDF needs 5: robot, link, visual, geometry, mesh)."""
MAX_JOINTS = 256
"""Most joints in one URDF file, branches included (a humanoid with hands has about 100)."""
MAX_CHAIN_JOINTS = 64
"""Most joints, of any type, on the chain from the root link to ``ee_link``."""
MAX_MESH_BYTES = 128 * 1024 * 1024
"""Largest total size of the visual mesh files of one robot, bytes (the Panda's are 10.6 MB)."""
MAX_LENGTH = 1e3
"""Largest |coordinate| of an origin, |size| of a shape and |limit| of a prismatic joint, m."""
MAX_ANGLE = 100.0
"""Largest |rpy angle| of an origin and |limit| of a revolute joint, rad (about 16 turns)."""
MAX_FACTOR = 1e3
"""Largest |component| of a joint axis or a mesh scale, and |multiplier| of a mimic joint."""

URDF_JOINT_TYPES = ("revolute", "continuous", "prismatic", "fixed", "floating", "planar")
"""Every joint type the URDF specification defines."""


class _OverBudgetError(Exception):
    """Raised from inside the expat callbacks to stop parsing at once."""


# ---------------------------------------------------------------------------------------------- the file
def read_urdf_bytes(path: Path) -> bytes:
    """The file's bytes, read only if it is a regular file within :data:`MAX_URDF_BYTES`.

    Never blocks: a FIFO, ``/dev/zero`` or a directory is refused from ``stat`` before it is opened,
    and the file is opened non-blocking and re-checked with ``fstat`` (it may have been swapped since).

    Raises:
        UrdfNotFoundError: Nothing exists at ``path``.
        UrdfFileError: A directory, a FIFO, a device or socket, or a file that cannot be read.
        UrdfTooLargeError: Larger than :data:`MAX_URDF_BYTES`.
    """
    _check_regular(path, _os_call(os.stat, path))
    fd = _os_call(os.open, path, os.O_RDONLY | os.O_NONBLOCK | getattr(os, "O_CLOEXEC", 0))
    with os.fdopen(fd, "rb") as handle:
        _check_regular(path, os.fstat(handle.fileno()))
        data = handle.read(MAX_URDF_BYTES + 1)
    if len(data) > MAX_URDF_BYTES:
        _too_big(path, len(data))
    return data


def _os_call(function, path: Path, *args):
    try:
        return function(path, *args)
    except FileNotFoundError:
        raise UrdfNotFoundError(path, "no such file") from None
    except NotADirectoryError:
        raise UrdfNotFoundError(path, "no such file (a parent of it is not a directory)") from None
    except OSError as exc:
        raise UrdfFileError(path, f"cannot be read: {exc.strerror or exc}") from None


def _check_regular(path: Path, status: os.stat_result) -> None:
    mode = status.st_mode
    if stat.S_ISDIR(mode):
        raise UrdfFileError(path, "is a directory, expected a .urdf file")
    if not stat.S_ISREG(mode):
        kind = (
            "a named pipe (FIFO)"
            if stat.S_ISFIFO(mode)
            else "a character device"
            if stat.S_ISCHR(mode)
            else "a block device"
            if stat.S_ISBLK(mode)
            else "a socket"
            if stat.S_ISSOCK(mode)
            else "not a file"
        )
        raise UrdfFileError(path, f"is not a regular file ({kind}), expected a .urdf file")
    if status.st_size > MAX_URDF_BYTES:
        _too_big(path, status.st_size)


def _too_big(path: Path, size: int) -> None:
    raise UrdfTooLargeError(
        path,
        "file size",
        size,
        MAX_URDF_BYTES,
        f"the file is {size / 2**20:.1f} MiB, over the loader's limit of {MAX_URDF_BYTES / 2**20:g} MiB",
    )


# ---------------------------------------------------------------------------------------------- the XML
def parse_xml(data: bytes, path: Path) -> ET.Element:
    """The ``<robot>`` element of ``data``, parsed strictly within the element and depth budget.

    A streaming pass (no tree) counts elements and depth and refuses a DOCTYPE (a URDF has none; entity
    declarations are how an XML file expands to gigabytes or pulls in other files) before the tree is
    built.

    Raises:
        UrdfError: Malformed XML (with the parser's message and position), a DOCTYPE, not a ``<robot>``
            or a robot without a name.
        UrdfTooLargeError: More than :data:`MAX_XML_ELEMENTS` elements or deeper than :data:`MAX_XML_DEPTH`.
    """
    counts = {"elements": 0, "depth": 0}
    scanner = expat.ParserCreate()

    def start(_name: str, _attributes: dict) -> None:
        counts["elements"] += 1
        counts["depth"] += 1
        if counts["elements"] > MAX_XML_ELEMENTS or counts["depth"] > MAX_XML_DEPTH:
            raise _OverBudgetError

    def end(_name: str) -> None:
        counts["depth"] -= 1

    def doctype(*_args: object) -> None:
        raise UrdfError(path, "it has a <!DOCTYPE> (entity declarations are not accepted in a URDF)")

    scanner.StartElementHandler, scanner.EndElementHandler = start, end
    scanner.StartDoctypeDeclHandler = doctype
    try:
        scanner.Parse(data, True)
    except expat.ExpatError as err:
        raise UrdfError(
            path, f"malformed XML: {expat.ErrorString(err.code)}: line {err.lineno}, column {err.offset}"
        ) from None
    except _OverBudgetError:
        if counts["depth"] > MAX_XML_DEPTH:
            raise UrdfTooLargeError(
                path, "XML depth", counts["depth"], MAX_XML_DEPTH, f"its elements nest deeper than {MAX_XML_DEPTH}"
            ) from None
        raise UrdfTooLargeError(
            path,
            "XML elements",
            counts["elements"],
            MAX_XML_ELEMENTS,
            f"it has more than {MAX_XML_ELEMENTS} XML elements (a URDF with {MAX_JOINTS} joints needs far fewer)",
        ) from None
    root = ET.fromstring(data)  # well-formed and small: checked above
    if root.tag != "robot":
        raise UrdfError(path, f"the root element is <{root.tag}>, expected <robot>")
    if not root.get("name"):
        raise UrdfError(path, "the <robot> element has no name attribute (the URDF specification requires one)")
    return root


# ---------------------------------------------------------------------------------------------- the tree
def check_tree(root: ET.Element, path: Path) -> tuple[str, tuple[str, ...]]:
    """Check that the links and joints form one tree; returns ``(root link, link names in file order)``.

    Raises:
        UrdfTooLargeError: More than :data:`MAX_JOINTS` joints (or that many links plus one).
        UrdfStructureError: A missing or duplicate name, an unknown joint type, a joint whose parent or
            child is missing or undefined, a joint from a link to itself, a link with two parents, a mimic
            joint that follows no actuated joint, no root or several roots, or a cycle.
        UrdfError: No link at all.
    """
    links, joints = root.findall("link"), root.findall("joint")
    for count, kind, limit in ((len(joints), "joints", MAX_JOINTS), (len(links), "links", MAX_JOINTS + 1)):
        if count > limit:
            raise UrdfTooLargeError(
                path, kind, count, limit, f"it has {count} {kind}, more than the {limit} the loader accepts"
            )
    link_names = _unique_names(links, "link", path)
    if not link_names:
        raise UrdfError(path, "it defines no link")
    defined = set(link_names)
    parent_of: dict[str, tuple[str, str]] = {}  # child link -> (joint, parent link)
    joint_names = _unique_names(joints, "joint", path)
    for name, joint in zip(joint_names, joints, strict=True):
        parent, child = _check_joint(joint, name, defined, path)
        if child in parent_of:
            other = parent_of[child][0]
            raise UrdfStructureError(
                path, f"link {child!r}", f"link {child!r} is the child of two joints ({other!r}, {name!r})"
            )
        parent_of[child] = (name, parent)
    _check_mimics(joints, joint_names, path)
    roots = [name for name in link_names if name not in parent_of]
    if len(roots) > 1:
        raise UrdfStructureError(path, "links", f"expected exactly one root link, found {', '.join(roots)}")
    reached = _reachable(roots, parent_of)
    unreached = [name for name in link_names if name not in reached]
    if unreached:
        cycle_links, cycle_joints = _cycle(unreached[0], parent_of)
        where = f"the root link {roots[0]!r} does not reach them" if roots else "so no link is the root"
        raise UrdfStructureError(
            path,
            f"joint {cycle_joints[0]!r}",
            f"joints {', '.join(map(repr, cycle_joints))} form a cycle ({' -> '.join(cycle_links)}); {where}",
        )
    return roots[0], link_names


def _unique_names(elements: Sequence[ET.Element], kind: str, path: Path) -> tuple[str, ...]:
    names: dict[str, None] = {}
    for i, element in enumerate(elements):
        name = element.get("name")
        if not name:
            raise UrdfStructureError(path, f"{kind} #{i + 1}", f"{kind} #{i + 1} in the file has no name attribute")
        if name in names:
            raise UrdfStructureError(
                path, f"{kind} {name!r}", f"{kind} {name!r} is defined twice ({kind} names must be unique)"
            )
        names[name] = None
    return tuple(names)


def _check_joint(joint: ET.Element, name: str, links: set[str], path: Path) -> tuple[str, str]:
    where = f"joint {name!r}"
    joint_type = joint.get("type")
    if joint_type not in URDF_JOINT_TYPES:
        raise UrdfStructureError(
            path, where, f"{where} has type {joint_type!r}: expected one of {', '.join(URDF_JOINT_TYPES)}"
        )
    ends = []
    for role in ("parent", "child"):
        element = joint.find(role)
        link = element.get("link") if element is not None else None
        if not link:
            raise UrdfStructureError(path, where, f'{where} has no <{role} link="..."/>')
        if link not in links:
            raise UrdfStructureError(path, where, f"{where} has {role} link {link!r}, which is not defined")
        ends.append(link)
    if ends[0] == ends[1]:
        raise UrdfStructureError(path, where, f"{where} connects link {ends[0]!r} to itself")
    return ends[0], ends[1]


def _check_mimics(joints: Sequence[ET.Element], names: Sequence[str], path: Path) -> None:
    # yourdfpy's display FK follows one mimic level and silently uses 0 for anything else.
    actuated = {n for n, j in zip(names, joints, strict=True) if j.get("type") != "fixed" and j.find("mimic") is None}
    for name, joint in zip(names, joints, strict=True):
        mimic = joint.find("mimic")
        if mimic is None or joint.get("type") == "fixed":
            continue
        target = mimic.get("joint")
        if target not in actuated:
            raise UrdfStructureError(
                path,
                f"joint {name!r}",
                f"joint {name!r} mimics {target!r}, which is not an actuated joint without a mimic of its own",
            )


def _reachable(roots: list[str], parent_of: dict[str, tuple[str, str]]) -> set[str]:
    children: dict[str, list[str]] = {}
    for child, (_, parent) in parent_of.items():
        children.setdefault(parent, []).append(child)
    reached, todo = set(roots), list(roots)
    while todo:
        for child in children.get(todo.pop(), ()):
            if child not in reached:
                reached.add(child)
                todo.append(child)
    return reached


def _cycle(start: str, parent_of: dict[str, tuple[str, str]]) -> tuple[list[str], list[str]]:
    """Links and joints of the cycle found by walking up from ``start``, in parent-to-child order.

    Every link the root does not reach has a parent that the root does not reach either, so the walk
    stays among finitely many links and must come back to one of them.
    """
    order: dict[str, int] = {}
    link = start
    while link not in order:
        order[link] = len(order)
        link = parent_of[link][1]
    walk = list(order)[order[link] :]  # child-to-parent
    links = [*walk[::-1], walk[-1]]
    return links, [parent_of[child][0] for child in links[1:]]


# ---------------------------------------------------------------------------------------------- numbers
def check_numbers(root: ET.Element, path: Path) -> None:
    """Check every number the chain or the display uses: present ones parse, are finite and within bounds.

    Origins (of joints, visuals, collisions and inertials), joint axes, limits and mimics, shape sizes,
    mesh scales and material colours. Masses and inertias, never used, are not checked.

    Raises:
        UrdfValueError: Naming the element, the attribute, its text and what was expected.
    """
    for link in root.findall("link"):
        owner = f"link {link.get('name')!r}"
        for kind in ("visual", "collision", "inertial"):
            for part in link.findall(kind):
                where = f"{owner} <{kind}>"
                _check_origin(part.find("origin"), where, path)
                geometry = part.find("geometry")
                if geometry is not None:
                    _check_geometry(geometry, where, path)
                _check_material(part.find("material"), where, path)
    for material in root.findall("material"):
        _check_material(material, f"material {material.get('name')!r}", path)
    for joint in root.findall("joint"):
        where = f"joint {joint.get('name')!r}"
        _check_origin(joint.find("origin"), where, path)
        prismatic = joint.get("type") == "prismatic"
        bound, unit = (MAX_LENGTH, "m") if prismatic else (MAX_ANGLE, "rad")
        for tag, attributes in (
            ("axis", {"xyz": (3, MAX_FACTOR, "")}),
            ("limit", {"lower": (1, bound, unit), "upper": (1, bound, unit)}),
            ("mimic", {"multiplier": (1, MAX_FACTOR, ""), "offset": (1, bound, unit)}),
        ):
            element = joint.find(tag)
            for attribute, (size, limit, unit_) in attributes.items():
                _check_numbers(element, attribute, f"{where} <{tag}>", path, (size,), limit, unit_)
        limit_element = joint.find("limit")
        for attribute in ("effort", "velocity"):
            _check_numbers(limit_element, attribute, f"{where} <limit>", path, (1,), math.inf, "", minimum=0.0)


def _check_origin(origin: ET.Element | None, where: str, path: Path) -> None:
    _check_numbers(origin, "xyz", f"{where} <origin>", path, (3,), MAX_LENGTH, "m")
    _check_numbers(origin, "rpy", f"{where} <origin>", path, (3,), MAX_ANGLE, "rad")


def _check_geometry(geometry: ET.Element, where: str, path: Path) -> None:
    for tag, attributes, sizes, bound, unit, minimum in (
        ("box", ("size",), (3,), MAX_LENGTH, "m", 0.0),
        ("cylinder", ("radius", "length"), (1,), MAX_LENGTH, "m", 0.0),
        ("capsule", ("radius", "length"), (1,), MAX_LENGTH, "m", 0.0),
        ("sphere", ("radius",), (1,), MAX_LENGTH, "m", 0.0),
        ("mesh", ("scale",), (1, 3), MAX_FACTOR, "", -MAX_FACTOR),
    ):
        for shape in geometry.findall(tag):
            for attribute in attributes:
                _check_numbers(shape, attribute, f"{where} <{tag}>", path, sizes, bound, unit, minimum=minimum)


def _check_material(material: ET.Element | None, where: str, path: Path) -> None:
    color = material.find("color") if material is not None else None
    _check_numbers(color, "rgba", f"{where} <color>", path, (4,), 1.0, "", minimum=0.0)


def _check_numbers(
    element: ET.Element | None,
    attribute: str,
    where: str,
    path: Path,
    sizes: tuple[int, ...],
    bound: float,
    unit: str,
    minimum: float | None = None,
) -> None:
    """Check ``element``'s ``attribute`` (if both exist): ``sizes`` numbers, finite, in [minimum, bound]."""
    text = element.get(attribute) if element is not None else None
    if text is None:
        return
    lower = -bound if minimum is None else minimum
    count = " or ".join(map(str, sizes))
    unit = f" {unit}" if unit else ""
    expected = f"{count} finite number(s) in [{lower:g}, {bound:g}]{unit}"
    try:
        values = [float(part) for part in text.split()]
    except ValueError:
        raise UrdfValueError(path, where, attribute, text, expected) from None
    if len(values) not in sizes or not all(math.isfinite(v) and lower <= v <= bound for v in values):
        raise UrdfValueError(path, where, attribute, text, expected)
