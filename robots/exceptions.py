"""Errors and warnings raised by :mod:`robots`.

Every error derives from :class:`fi_core.FiError` (through :class:`RobotError`) and also from the
matching built-in, so ``except KeyError`` or ``except ValueError`` keep working. Messages name the
offender, its value and the valid choices; the data is also kept as attributes.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from fi_core import FiError


class RobotError(FiError):
    """Base class of the errors raised while loading a robot."""


class _PlainKeyError(KeyError):
    # KeyError.__str__ quotes its argument ("'unknown robot ...'"); show the message as written.
    def __str__(self) -> str:
        return str(self.args[0]) if self.args else ""


class UnknownRobotError(RobotError, _PlainKeyError):
    """A name that is neither a bundled robot nor the path of an existing file.

    Attributes:
        robot: The name asked for.
        available: The bundled robot names.
    """

    def __init__(self, robot: str, available: Sequence[str]) -> None:
        self.robot = robot
        self.available = tuple(available)
        super().__init__(
            f"unknown robot {robot!r}: expected one of the bundled robots "
            f"{', '.join(self.available)} or the path of a .urdf file"
        )


class UnknownLinkError(RobotError, _PlainKeyError):
    """An ``ee_link`` that the URDF does not define.

    Attributes:
        link: The link name asked for.
        links: The links the URDF defines, in file order.
        urdf_path: The URDF file.
    """

    def __init__(self, link: str, links: Sequence[str], urdf_path: Path) -> None:
        self.link = link
        self.links = tuple(links)
        self.urdf_path = Path(urdf_path)
        super().__init__(f"unknown ee_link {link!r} in {self.urdf_path}: expected one of {', '.join(self.links)}")


class UrdfError(RobotError, ValueError):
    """A URDF file that cannot be used: malformed XML, not a URDF, or an inconsistent model.

    Attributes:
        urdf_path: The URDF file.
        reason: What is wrong (for malformed files, the parser's own message).
    """

    def __init__(self, urdf_path: Path | str, reason: str) -> None:
        self.urdf_path = Path(urdf_path)
        self.reason = reason
        super().__init__(f"cannot load URDF {self.urdf_path}: {reason}")


class UrdfNotFoundError(UrdfError, FileNotFoundError):
    """The URDF file does not exist (or a bundled robot's data package is not installed)."""


class UrdfFileError(UrdfError, OSError):
    """The path exists but is not a readable regular file (a directory, a FIFO, a device...)."""


class UrdfTooLargeError(UrdfError):
    """A URDF beyond the loader's budget (file size, XML elements or depth, joints, chain length, meshes).

    Attributes:
        quantity: What was counted (``"file size"``, ``"joints"``...).
        value: How much the file has.
        limit: The most the loader accepts.
    """

    def __init__(self, urdf_path: Path | str, quantity: str, value: float, limit: float, reason: str) -> None:
        self.quantity = quantity
        self.value = value
        self.limit = limit
        super().__init__(urdf_path, reason)


class UrdfStructureError(UrdfError):
    """The links and joints do not form one tree (cycle, two parents, missing or duplicate names...).

    Attributes:
        element: The offending element, e.g. ``"joint 'j2'"`` or ``"link 'a'"`` (named in the reason too).
    """

    def __init__(self, urdf_path: Path | str, element: str, reason: str) -> None:
        self.element = element
        super().__init__(urdf_path, reason)


class UrdfValueError(UrdfError):
    """A number in the URDF that is malformed, not finite or beyond the loader's sane bounds.

    Attributes:
        element: Where it is, e.g. ``"joint 'j1' <origin>"``.
        attribute: The XML attribute (``"xyz"``, ``"rpy"``, ``"lower"``...).
        value: The attribute's text as written.
    """

    def __init__(self, urdf_path: Path | str, element: str, attribute: str, value: str, expected: str) -> None:
        self.element = element
        self.attribute = attribute
        self.value = value
        shown = value if len(value) <= 60 else value[:57] + "..."
        super().__init__(urdf_path, f"{element} {attribute}={shown!r}: expected {expected}")


class UnsupportedJointError(UrdfError):
    """A joint on the chain from the root to ``ee_link`` whose type the chain cannot represent.

    Attributes:
        joint: The joint's name.
        joint_type: Its URDF type (``"floating"``, ``"planar"``, or ``"mimic"`` for a mimic joint).
        supported: The supported URDF joint types.
    """

    def __init__(self, urdf_path: Path | str, joint: str, joint_type: str, supported: Sequence[str]) -> None:
        self.joint = joint
        self.joint_type = joint_type
        self.supported = tuple(supported)
        super().__init__(
            urdf_path,
            f"joint {joint!r} has unsupported type {joint_type!r}: expected one of "
            f"{', '.join(self.supported)} (choose another ee_link to leave it off the chain)",
        )


class NoActuatedJointError(UrdfError):
    """The chain from the root to ``ee_link`` has no revolute, continuous or prismatic joint.

    Attributes:
        ee_link: The chain's last link.
        joints: The (fixed) joints on the chain.
    """

    def __init__(self, urdf_path: Path | str, ee_link: str, joints: Sequence[str]) -> None:
        self.ee_link = ee_link
        self.joints = tuple(joints)
        shown = ", ".join(self.joints) if self.joints else "none"
        super().__init__(
            urdf_path,
            f"the chain from the root to ee_link {ee_link!r} has no actuated joint (joints on it: {shown}); "
            "choose an ee_link further from the root",
        )


class MeshNotFoundWarning(UserWarning):
    """A visual mesh file that is missing or unreadable; a placeholder sphere is shown instead."""
