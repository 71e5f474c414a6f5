"""Bundled robots loaded once per process, for apps that switch between robots again and again.

:func:`robots.load` keeps no state: every call parses the URDF again and returns a new model. An app that
switches back to a robot it showed before (a lesson step after a paper case, Restore defaults) would parse it
again and, worse, could not tell that it is the same robot, so its view would load the meshes again.
:func:`shared` returns the same :class:`~robots.robot_model.RobotModel` for the same bundled name and end
effector. Sharing is safe because a model cannot be changed: the dataclass is frozen, its arrays are
read-only, and so are its ``fi_core.Chain``'s. User URDF files are never cached (the file may change).
"""

from __future__ import annotations

import threading

from robots.exceptions import UnknownRobotError
from robots.registry import BUNDLED, available, load
from robots.robot_model import RobotModel

_MODELS: dict[tuple[str, str | None], RobotModel] = {}
_LOCK = threading.Lock()


def shared(name: str, ee_link: str | None = None) -> RobotModel:
    """The bundled robot ``name`` (with this end effector), loaded on the first call and shared after.

    Threads: safe; two first calls at once may both load, and one model is kept.

    Raises:
        UnknownRobotError: ``name`` is not a bundled robot (a path too: files are not shared); lists them.
        UnknownLinkError: ``ee_link`` is not a link of the robot (lists the links).
    """
    key = (name, ee_link)
    with _LOCK:
        model = _MODELS.get(key)
    if model is not None:
        return model
    if not isinstance(name, str) or name not in BUNDLED:
        raise UnknownRobotError(name, available())
    model = load(name, ee_link=ee_link)
    with _LOCK:
        return _MODELS.setdefault(key, model)
