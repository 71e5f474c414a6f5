"""robots: URDF files to fi_core chains, plus the bundled arms (the paper's and real ones).

>>> import robots
>>> robots.available()
['zebra_zero', 'planar_3r', 'ur5', 'panda', 'puma560']
>>> model = robots.load("ur5")            # or robots.load("/path/arm.urdf", ee_link="tool0")
>>> model.fk(model.q_default).shape, model.jacobian(model.q_default).shape
((4, 4), (6, 6))

``robots.shared("ur5")`` returns one model per bundled robot for the whole process (a model and its chain are
read-only), for apps that switch between robots. The chain is built once at load time and never touches
yourdfpy; ``model.new_urdf()`` gives a fresh yourdfpy object (meshes loaded) for display.
"""

from robots.exceptions import (
    MeshNotFoundWarning,
    NoActuatedJointError,
    RobotError,
    UnknownLinkError,
    UnknownRobotError,
    UnsupportedJointError,
    UrdfError,
    UrdfFileError,
    UrdfNotFoundError,
    UrdfStructureError,
    UrdfTooLargeError,
    UrdfValueError,
)
from robots.registry import BUNDLED, MODELS_DIR, available, load
from robots.robot_model import RobotModel
from robots.shared import shared
from robots.urdf_checks import MAX_CHAIN_JOINTS, MAX_JOINTS, MAX_MESH_BYTES, MAX_URDF_BYTES
from robots.urdf_loader import SUPPORTED_JOINT_TYPES

__all__ = [
    "BUNDLED",
    "MAX_CHAIN_JOINTS",
    "MAX_JOINTS",
    "MAX_MESH_BYTES",
    "MAX_URDF_BYTES",
    "MODELS_DIR",
    "SUPPORTED_JOINT_TYPES",
    "MeshNotFoundWarning",
    "NoActuatedJointError",
    "RobotError",
    "RobotModel",
    "UnknownLinkError",
    "UnknownRobotError",
    "UnsupportedJointError",
    "UrdfError",
    "UrdfFileError",
    "UrdfNotFoundError",
    "UrdfStructureError",
    "UrdfTooLargeError",
    "UrdfValueError",
    "available",
    "load",
    "shared",
]
