"""Scenario files: a demo's setup as a small JSON file, saved from a frame and set up again on a session.

A scenario holds what a teacher prepares (SI units, angles in rad, quaternions wxyz)::

    {"format": "fi-demo scenario", "version": 1, "robot": "ur5", "case": null,
     "task": "pose", "method": "fi", "law": "composite", "modified": true,
     "gains": {"gamma": 1e4, "lambda_p": 5, "lambda_o": 5, "dls_delta": 0.03, "dls_w0": 1e-3},
     "joint_speed_limit": 6.28, "ghosts": ["dls", "pinv"], "q": [...], "joint_mask": [true, ...],
     "target": {"source": "drag", "speed": 1.0, "position": [x, y, z], "wxyz": [w, x, y, z]},
     "obstacle": {"enabled": false, "center": [...], "wxyz": [...], "radii": [...], "alpha": 1.0,
                  "control_points": "ee"},
     "joint_limits": {"enabled": false, "clamp": false, "gain": 1.0}}

:func:`parse_scenario` reads one (any bad file gets :class:`ScenarioFileError`, one line naming what is wrong:
not JSON, not a scenario, a newer version, a robot that is not bundled, a field of the wrong type);
:func:`set_up` applies it through the session's own commands, so every value is validated as if a browser
had sent it (a rejected value raises, naming it). A paper case (``"case"``) sets up the case, then only the
method and the ghosts.
"""

from __future__ import annotations

import json
import math
from dataclasses import dataclass
from typing import Any

import numpy as np

import fi_core as fc
from app.lessons.lesson import Scene
from app.session import commands as cmd
from app.session import lesson_player
from app.session import teach_commands as tc

FORMAT = "fi-demo scenario"
VERSION = 1
"""The version this fi-demo writes and the newest it reads."""
MAX_BYTES = 64 * 1024
"""A scenario is small: a larger file is refused before parsing."""
GAIN_NAMES = ("gamma", "lambda_p", "lambda_o", "dls_delta", "dls_w0")


class ScenarioFileError(fc.FiError, ValueError):
    """A scenario file that cannot be used; the message is one line naming what is wrong."""


@dataclass(frozen=True)
class Scenario:
    """A parsed, type-checked scenario (values are range-checked when set up)."""

    data: dict[str, Any]


def scenario_of(frame: Any) -> dict[str, Any]:
    """The scenario of a frame (``app.session.frame.Frame``): everything :func:`set_up` restores."""
    p = frame.params
    o = frame.obstacle
    gains = {name: float(getattr(p, name)) for name in GAIN_NAMES if np.ndim(getattr(p, name)) == 0}
    return {
        "format": FORMAT,
        "version": VERSION,
        "robot": frame.robot.name,
        "case": frame.case,
        "task": p.task,
        "method": p.method,
        "law": p.law,
        "modified": bool(p.modified),
        "gains": gains,
        "joint_speed_limit": None if p.joint_speed_limit is None else float(p.joint_speed_limit),
        "ghosts": list(frame.ghost_choices),
        "q": [float(v) for v in frame.arms["main"].q],
        "joint_mask": None if p.joint_mask is None else [bool(m) for m in p.joint_mask],
        "target": {
            "source": frame.target_source,
            "speed": float(frame.trajectory_speed),
            "position": [float(v) for v in frame.target_position],
            "wxyz": [float(v) for v in frame.target_wxyz],
        },
        "obstacle": {
            "enabled": bool(o.enabled),
            "center": [float(v) for v in o.center],
            "wxyz": [float(v) for v in o.wxyz],
            "radii": [float(v) for v in o.radii],
            "alpha": float(o.alpha),
            "control_points": o.control_point_mode,
        },
        "joint_limits": {
            "enabled": bool(frame.joint_limits.enabled),
            "clamp": bool(frame.joint_limits.clamp),
            "gain": float(frame.joint_limits.gain),
        },
    }


def dumps(frame: Any) -> bytes:
    """The scenario of a frame as UTF-8 JSON."""
    return (json.dumps(scenario_of(frame), indent=2, allow_nan=False) + "\n").encode("utf-8")


def _fail(where: str, value: Any, expected: str) -> ScenarioFileError:
    text = repr(value)
    text = text if len(text) <= 40 else text[:37] + "..."
    return ScenarioFileError(f"scenario file: {where} = {text} is not {expected}")


def _numbers(where: str, value: Any, size: int | None) -> list[float]:
    ok = isinstance(value, list) and (size is None or len(value) == size)
    ok = ok and all(isinstance(v, (int, float)) and not isinstance(v, bool) and math.isfinite(v) for v in value)
    if not ok:
        raise _fail(where, value, f"a list of {size or 'some'} finite numbers")
    return [float(v) for v in value]


def _typed(data: dict, key: str, kinds: tuple[type, ...], expected: str, optional: bool = False) -> Any:
    if key not in data:
        if optional:
            return None
        raise ScenarioFileError(f"scenario file: {key!r} is missing")
    value = data[key]
    if value is None and optional:
        return None
    if not isinstance(value, kinds) or (isinstance(value, bool) and bool not in kinds):
        raise _fail(key, value, expected)
    return value


def parse_scenario(raw: bytes | str, bundled: tuple[str, ...]) -> Scenario:
    """Read and type-check a scenario file's content.

    Args:
        raw: The file's bytes (UTF-8 JSON) or text.
        bundled: The robots this fi-demo bundles (``robots.available()``).

    Raises:
        ScenarioFileError: one line naming what is wrong.
    """
    if len(raw) > MAX_BYTES:
        raise ScenarioFileError(f"scenario file: {len(raw)} bytes, more than a scenario's {MAX_BYTES}")
    try:
        data = json.loads(raw)
    except (json.JSONDecodeError, UnicodeDecodeError) as exc:
        raise ScenarioFileError(f"scenario file: not JSON ({exc})") from None
    if not isinstance(data, dict) or data.get("format") != FORMAT:
        raise ScenarioFileError(f'scenario file: not an fi-demo scenario (no "format": "{FORMAT}")')
    version = data.get("version")
    if isinstance(version, bool) or not isinstance(version, int) or version < 1:
        raise _fail("version", version, "a positive integer")
    if version > VERSION:
        raise ScenarioFileError(
            f"scenario file: made by a newer fi-demo (version {version}; this one reads up to {VERSION})"
        )
    robot = _typed(data, "robot", (str,), "a robot name")
    if robot not in bundled:
        raise ScenarioFileError(f"scenario file: robot {robot!r} is not bundled (bundled: {', '.join(bundled)})")
    _typed(data, "case", (str,), "a paper case name", optional=True)
    for key in ("task", "method", "law"):
        _typed(data, key, (str,), "a name", optional=True)
    _typed(data, "modified", (bool,), "true or false", optional=True)
    gains = _typed(data, "gains", (dict,), "an object of gains", optional=True) or {}
    for name, value in gains.items():
        if name not in GAIN_NAMES:
            raise _fail(f"gains.{name}", value, "a known gain (" + ", ".join(GAIN_NAMES) + ")")
        if isinstance(value, bool) or not isinstance(value, (int, float)) or not math.isfinite(value):
            raise _fail(f"gains.{name}", value, "a finite number")
    _typed(data, "joint_speed_limit", (int, float), "a number (rad/s)", optional=True)
    ghosts = _typed(data, "ghosts", (list,), "a list of ghost methods", optional=True) or []
    if not all(isinstance(g, str) for g in ghosts):
        raise _fail("ghosts", ghosts, "a list of ghost methods")
    if data.get("q") is not None:
        _numbers("q", data["q"], None)
    mask = _typed(data, "joint_mask", (list,), "a list of true/false", optional=True)
    if mask is not None and not all(isinstance(m, bool) for m in mask):
        raise _fail("joint_mask", mask, "a list of true/false")
    target = _typed(data, "target", (dict,), "an object", optional=True) or {}
    for key, size in (("position", 3), ("wxyz", 4)):
        if target.get(key) is not None:
            _numbers(f"target.{key}", target[key], size)
    obstacle = _typed(data, "obstacle", (dict,), "an object", optional=True) or {}
    for key, size in (("center", 3), ("wxyz", 4), ("radii", 3)):
        if obstacle.get(key) is not None:
            _numbers(f"obstacle.{key}", obstacle[key], size)
    _typed(data, "joint_limits", (dict,), "an object", optional=True)
    return Scenario(data)


def set_up(s: Any, scenario: Scenario, apply: lesson_player.Apply) -> None:
    """Set a scenario up on the session: its robot (loaded first if needed) or case, then every setting.

    Raises:
        fi_core.FiError: a value the session refuses (names it); what came before it stays applied.
    """
    d = scenario.data
    target = d.get("target") or {}
    source = target.get("source") or "drag"
    case = d.get("case")
    scene = Scene(
        robot=None if case else d["robot"],
        case=case,
        target=None if case or source == "drag" else source,
        method=d.get("method"),
        task=d.get("task"),
        ghosts=tuple(d.get("ghosts") or ()),
        gains={k: float(v) for k, v in (d.get("gains") or {}).items()}
        | ({"speed": float(target["speed"])} if "speed" in target else {}),
    )
    lesson_player.set_up(s, scene, apply)
    if case:
        return
    if s.pending:
        lesson_player.after_load(s, lambda: _settings(s, d, apply))
    else:
        _settings(s, d, apply)


def _settings(s: Any, d: dict, apply: lesson_player.Apply) -> None:
    """Everything a lesson scene does not hold: law, speed limit, joint locks, q, target pose, obstacle, limits."""
    changes = {k: d[k] for k in ("law", "modified") if d.get(k) is not None}
    if changes:
        apply(s, cmd.UpdateParams(tuple(changes.items())))
    if d.get("joint_speed_limit") is not None:
        apply(s, cmd.SetSpeedLimit(float(d["joint_speed_limit"])))
    for i, locked in enumerate(not m for m in (d.get("joint_mask") or [])):
        apply(s, cmd.SetJointLock(i, locked))
    if d.get("q") is not None:
        apply(s, tc.SetArmConfiguration(tuple(d["q"])))
    target = d.get("target") or {}
    source = target.get("source") or "drag"
    if source == "drag" and target.get("position") is not None:
        apply(s, cmd.SetTarget(tuple(target["position"]), tuple(target.get("wxyz") or (1.0, 0.0, 0.0, 0.0))))
    elif source != "drag":  # the teleport put the target on the end-effector: the trajectory starts from there
        apply(s, cmd.SetTargetSource(source))
        apply(s, cmd.SetTrajectorySpeed(float(target.get("speed", 1.0))))
    o = d.get("obstacle") or {}
    if o:
        apply(s, cmd.UpdateObstacle(alpha=o.get("alpha"), radii=_tuple(o.get("radii")),
                                    control_points=o.get("control_points")))  # fmt: skip
        if o.get("center") is not None:
            apply(s, cmd.SetObstaclePose(tuple(o["center"]), tuple(o.get("wxyz") or (1.0, 0.0, 0.0, 0.0))))
        apply(s, cmd.UpdateObstacle(enabled=bool(o.get("enabled", False))))
    limits = d.get("joint_limits") or {}
    if limits:
        apply(s, cmd.SetJointLimits(enabled=limits.get("enabled"), clamp=limits.get("clamp"), gain=limits.get("gain")))


def _tuple(value: Any) -> tuple | None:
    return None if value is None else tuple(value)
