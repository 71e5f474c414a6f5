"""Check a decoded client message against the field annotations of viser's own message class.

viser 1.1.1 builds a message from whatever a client sends: a missing field or an unknown one raises in its
receive loop (a traceback, and the connection torn down), a tuple of the wrong length only warns and is
stored as sent (a gizmo position ``[0.3]``), and NaN passes everywhere. Checking each field against the
annotation viser itself declares (``Tuple[float, float, float]``, ``Optional[int]``, ``Literal[...]``) rejects
all of that generically, before viser decodes the message.
"""

from __future__ import annotations

import dataclasses
import functools
import math
from typing import Any, Literal, Union, get_args, get_origin

from typing_extensions import get_type_hints

from app.guard.errors import GuardError


class MalformedMessageError(GuardError, ValueError):
    """A client message does not match its declared shape (internal: turned into one log line, never raised out)."""


@dataclasses.dataclass(frozen=True)
class _Field:
    name: str
    annotation: Any
    required: bool


@functools.cache
def _fields(message_cls: type) -> tuple[_Field, ...]:
    hints = get_type_hints(message_cls)
    return tuple(
        _Field(
            f.name,
            hints[f.name],
            f.default is dataclasses.MISSING and f.default_factory is dataclasses.MISSING,
        )
        for f in dataclasses.fields(message_cls)
        if f.init and f.name in hints
    )


def check_message(mapping: dict[str, Any], message_cls: type) -> None:
    """Check the fields of ``mapping`` (the decoded message, without ``type``) against ``message_cls``.

    Raises:
        MalformedMessageError: a required field is missing, a field is unknown, or a value does not match its
            annotation (wrong type, wrong tuple length, a non-finite float, a string outside a ``Literal``).
    """
    fields = {f.name: f for f in _fields(message_cls)}
    for key in mapping:
        if key not in fields:
            raise MalformedMessageError(f"unknown field {key!r}")
    for field in fields.values():
        if field.name not in mapping:
            if field.required:
                raise MalformedMessageError(f"missing field {field.name!r}")
            continue
        check_value(mapping[field.name], field.annotation, field.name)


def is_real(value: Any) -> bool:
    """A finite int or float (a bool is not a number here)."""
    return isinstance(value, (int, float)) and not isinstance(value, bool) and math.isfinite(value)


def check_value(value: Any, annotation: Any, where: str) -> None:
    """Check one value against a type annotation; see :func:`check_message`.

    Raises:
        MalformedMessageError: naming ``where`` and what was expected.
    """
    origin = get_origin(annotation)
    if annotation is Any:
        _check_finite_tree(value, where)
    elif annotation is float:
        if not is_real(value):
            raise MalformedMessageError(f"{where}: expected a finite number, got {value!r}")
    elif annotation is int:
        if not (isinstance(value, int) and not isinstance(value, bool)):
            raise MalformedMessageError(f"{where}: expected an integer, got {value!r}")
    elif annotation in (bool, str, bytes):
        if type(value) is not annotation:
            raise MalformedMessageError(f"{where}: expected {annotation.__name__}, got {type(value).__name__}")
    elif annotation is type(None):
        if value is not None:
            raise MalformedMessageError(f"{where}: expected null, got {value!r}")
    elif origin is Union:
        _check_union(value, get_args(annotation), where)
    elif origin is Literal:
        if value not in get_args(annotation) or isinstance(value, bool) != isinstance(get_args(annotation)[0], bool):
            raise MalformedMessageError(f"{where}: expected one of {get_args(annotation)}, got {value!r}")
    elif origin is tuple:
        _check_tuple(value, get_args(annotation), where)
    elif origin is dict:
        key_type, value_type = get_args(annotation)
        if not isinstance(value, dict):
            raise MalformedMessageError(f"{where}: expected a map, got {type(value).__name__}")
        for key, item in value.items():
            check_value(key, key_type, f"{where} key")
            check_value(item, value_type, f"{where}[{key!r}]")
    else:  # an annotation no client->server message of viser 1.1.1 uses: refuse rather than guess
        raise MalformedMessageError(f"{where}: unsupported field type {annotation!r}")


def _check_union(value: Any, arms: tuple[Any, ...], where: str) -> None:
    for arm in arms:
        try:
            check_value(value, arm, where)
        except MalformedMessageError:
            continue
        return
    raise MalformedMessageError(f"{where}: {value!r} matches none of {arms}")


def _check_tuple(value: Any, args: tuple[Any, ...], where: str) -> None:
    if not isinstance(value, (list, tuple)):
        raise MalformedMessageError(f"{where}: expected an array, got {type(value).__name__}")
    if len(args) == 2 and args[1] is Ellipsis:
        args = (args[0],) * len(value)
    elif len(value) != len(args):
        raise MalformedMessageError(f"{where}: expected {len(args)} elements, got {len(value)}")
    for i, (item, arm) in enumerate(zip(value, args, strict=True)):
        check_value(item, arm, f"{where}[{i}]")


def _check_finite_tree(value: Any, where: str) -> None:
    """An ``Any`` field (a GUI update's value) may hold anything msgpack carries, but no NaN or inf."""
    if isinstance(value, float) and not math.isfinite(value):
        raise MalformedMessageError(f"{where}: non-finite number {value!r}")
    if isinstance(value, (list, tuple)):
        for i, item in enumerate(value):
            _check_finite_tree(item, f"{where}[{i}]")
    elif isinstance(value, dict):
        for key, item in value.items():
            _check_finite_tree(item, f"{where}[{key!r}]")


__all__ = ["MalformedMessageError", "check_message", "check_value", "is_real"]
